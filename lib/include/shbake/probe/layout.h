// Where each texel of a probe image looks, and how much of the sphere it
// covers, for every supported layout. All directions are in the glTF world
// frame (right-handed, +Y up).
//
//  latlong     2:1  SPEC §2: pixel (c, r) looks toward
//                   (−sinθ cosφ, cosθ, −sinθ sinφ), θ = π(r+½)/H, φ = 2π(c+½)/W;
//                   top row +Y, centre column +X, u = ¾ is +Z. Exact solid angles.
//  hcross      4:3  cube faces in OpenGL orientation:      +Y
//                                                       −X +Z +X −Z
//                                                          −Y
//  vcross      3:4  +Y / −X +Z +X / −Y / −Z, the −Z face turned 180° (so it
//                   continues −Y), as HDRShop and CubeMapGen write it
//  hstrip      6:1  faces left to right +X −X +Y −Y +Z −Z
//  vstrip      1:6  faces top to bottom +X −X +Y −Y +Z −Z
//  faces            six square files in that order (read as a vstrip)
//  angular     1:1  Debevec's angular map: the centre looks toward −Z,
//                   image up is +Y, right is +X; radius r ∈ [0, 1] maps
//                   linearly to the angle πr from −Z, the rim is +Z
//  mirrorball  1:1  a mirror ball photographed along −Z (camera at +Z): the
//                   centre reflects +Z (toward the camera), image up is +Y,
//                   right is +X, the rim is −Z
// Cube faces follow the OpenGL cube-map table (face s, t ∈ [−1, 1], t down
// the image): +X (1, −t, −s), −X (−1, −t, s), +Y (s, 1, t), −Y (s, −1, −t),
// +Z (s, −t, 1), −Z (−s, −t, −1). Cube texel solid angles are exact (the
// atan formula for a rectangle on the unit-distance face). Angular and
// mirror-ball texels are integrated on a 4×4 sub-grid of each pixel (the
// disc's rim cuts pixels), so their solid angles sum to 4π within ~1e-4.
#pragma once
#include <array>
#include <string>

#include "shbake/core/math.h"

namespace shbake {

enum class Layout { LatLong, CrossHorizontal, CrossVertical, StripHorizontal, StripVertical, Faces, Angular, MirrorBall };

constexpr const char* kLayoutList =
    "latlong (2:1), hcross (4:3), vcross (3:4), hstrip (6:1), vstrip (1:6), faces (six files), angular (1:1), "
    "mirrorball (1:1)";

const char* layoutName(Layout);
// A name of kLayoutList; throws Error("", ...) listing them otherwise.
Layout layoutFromName(const std::string& name);

// The layout a W×H image has by its aspect ratio. Throws Error(path, ...)
// listing the accepted layouts for a 1:1 image (angular or mirror ball: say
// which with --layout) or an aspect ratio no layout has.
Layout detectLayout(int width, int height, const std::string& path);
// Throws Error(path, ...) unless a W×H image can hold `layout`.
void checkLayout(Layout layout, int width, int height, const std::string& path);

// u = (c+½)/W, v = (r+½)/H for lat-long.
Vec3 latlongDirection(double u, double v);
double latlongSolidAngle(int row, int width, int height);

// Face 0..5 = +X −X +Y −Y +Z −Z; s, t ∈ [−1, 1] (t grows down the image).
// Not normalised: the point on the unit-distance face.
Vec3 cubeFaceDirection(int face, double s, double t);
// Exact solid angle of texel (c, r) of an n×n face.
double cubeTexelSolidAngle(int c, int r, int n);
// u, v ∈ [−1, 1], v up; unit direction, or {0, 0, 0} outside the disc.
Vec3 angularDirection(double u, double v);
Vec3 mirrorBallDirection(double u, double v);

// Texel (c, r) of a W×H image in `layout`: the unit direction of its centre,
// its solid angle ∫dω, and its vector solid angle ∫ω dω (exact for lat-long
// and cube texels, on the 4×4 sub-grid for discs), with which
// ∫_texel n·ω dω = n·vector exactly. solidAngle is 0 for texels that are not
// part of the sphere (cross padding, corners outside the disc).
struct Texel {
    Vec3 direction{0, 0, 0};
    double solidAngle = 0;
    Vec3 vector{0, 0, 0};
};
Texel texelGeometry(Layout layout, int c, int r, int width, int height);

}  // namespace shbake
