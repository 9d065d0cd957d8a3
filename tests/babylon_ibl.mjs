// Loads a glTF written by `shbake prt --ibl` with Babylon.js's own glTF
// loader (@babylonjs/loaders' EXT_lights_image_based, unchanged) in a
// NullEngine, and prints as JSON what Babylon made of it against shbake's SH
// of the same probe (SH.json from `shbake project --lmax 2`):
//  - shError: the largest |π Σ h·y(n_B) − E(n)| / mean E over 400 normals n
//    of a Fibonacci sphere, where h is the preScaledHarmonics of the
//    sphericalPolynomial Babylon's loader derived (what its PBR shader sums,
//    harmonicsFunctions, with its basis), n_B the normal n carried through
//    the loader's __root__ node (Babylon's world), and E(n) = Σ Â_l L_lm
//    Y_lm(n) from SH.json (shbake's basis, SPEC §2);
//  - mirrorControl / scaleControl: the same error with n_B = n (the root
//    ignored) and with Babylon's harmonics taken as radiance (× Â_l once
//    more): negative controls that must be large;
//  - mips: per mip, the 6 faces' PNG width, height, bit depth and colour
//    type (from their IHDR), and lodGenerationScale as the loader set it.
// Two things are replaced, both the GPU's side, which a NullEngine lacks:
// the engine's createRawCubeTexture (an InternalTexture with no GPU memory,
// as NullEngine's own createRawTexture makes for 2-D textures) and
// RawCubeTexture.updateRGBDAsync, the decoding and upload of the faces
// (Node has no image decoder either): it records what the loader passes it
// (the faces' PNG bytes, the sphericalPolynomial, lodGenerationScale).
// Usage: node tests/babylon_ibl.mjs NPM_DIR BAKED.glb SH.json
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [npmDir, glbFile, shFile] = process.argv.slice(2);
const mod = (p) => import(pathToFileURL(path.join(npmDir, 'node_modules', p)).href);
// Only the modules used (the whole index takes seconds to load).
const core = {
  ...(await mod('@babylonjs/core/Engines/nullEngine.js')),
  ...(await mod('@babylonjs/core/scene.js')),
  ...(await mod('@babylonjs/core/Loading/sceneLoader.js')),
  ...(await mod('@babylonjs/core/Materials/Textures/rawCubeTexture.js')),
  ...(await mod('@babylonjs/core/Materials/Textures/internalTexture.js')),
  ...(await mod('@babylonjs/core/Maths/math.vector.js')),
  ...(await mod('@babylonjs/core/Misc/logger.js')),
};
await mod('@babylonjs/loaders/glTF/2.0/index.js');

let captured = null;
core.RawCubeTexture.prototype.updateRGBDAsync = function (data, sphericalPolynomial, lodScale, lodOffset) {
  captured = { data, sphericalPolynomial, lodScale, lodOffset };
  this.sphericalPolynomial = sphericalPolynomial;
  return Promise.resolve();
};

core.Logger.LogLevels = core.Logger.WarningLogLevel | core.Logger.ErrorLogLevel;  // stdout is the JSON
const engine = new core.NullEngine();
engine.createRawCubeTexture = function (data, size, format, type, generateMipMaps, invertY, samplingMode) {
  const texture = new core.InternalTexture(this, core.InternalTextureSource.CubeRaw);
  texture.isCube = true;
  texture.baseWidth = texture.baseHeight = texture.width = texture.height = size;
  Object.assign(texture, { format, type, generateMipMaps, invertY, samplingMode });
  return texture;
};
const scene = new core.Scene(engine);
const bytes = new Uint8Array(readFileSync(glbFile));
await core.SceneLoader.AppendAsync('', bytes, scene, undefined, '.glb');
if (!captured) throw new Error('the loader did not load EXT_lights_image_based');
if (scene.environmentTexture == null) throw new Error('no scene.environmentTexture');

const root = scene.getMeshByName('__root__');
root.computeWorldMatrix(true);
const world = root.getWorldMatrix();
const h = captured.sphericalPolynomial.preScaledHarmonics;
// Babylon's shader (harmonicsFunctions, SPHERICAL_HARMONICS): Σ h_i trig_i(n).
const babylonE = (n) => {
  const t = [1, n.y, n.z, n.x, n.y * n.x, n.y * n.z, 3 * n.z * n.z - 1, n.z * n.x, n.x * n.x - n.y * n.y];
  const c = [h.l00, h.l1_1, h.l10, h.l11, h.l2_2, h.l2_1, h.l20, h.l21, h.l22];
  const e = [0, 0, 0];
  for (let i = 0; i < 9; ++i) { e[0] += c[i].x * t[i]; e[1] += c[i].y * t[i]; e[2] += c[i].z * t[i]; }
  return e.map((v) => Math.PI * v);
};
// Babylon's harmonics read as radiance: each band × Â_l / π once more (the control).
const scaledE = (n) => {
  const t = [1, n.y, n.z, n.x, n.y * n.x, n.y * n.z, 3 * n.z * n.z - 1, n.z * n.x, n.x * n.x - n.y * n.y];
  const c = [h.l00, h.l1_1, h.l10, h.l11, h.l2_2, h.l2_1, h.l20, h.l21, h.l22];
  const k = [1, 2 / 3, 2 / 3, 2 / 3, 1 / 4, 1 / 4, 1 / 4, 1 / 4, 1 / 4];
  const e = [0, 0, 0];
  for (let i = 0; i < 9; ++i) { e[0] += k[i] * c[i].x * t[i]; e[1] += k[i] * c[i].y * t[i]; e[2] += k[i] * c[i].z * t[i]; }
  return e.map((v) => Math.PI * v);
};

const sh = JSON.parse(readFileSync(shFile, 'utf8'));
const L = sh.coefficients;
const A = [Math.PI, 2 * Math.PI / 3, Math.PI / 4];
const shbakeE = (x, y, z) => {
  const Y = [0.282094791773878, 0.48860251190292 * y, 0.48860251190292 * z, 0.48860251190292 * x,
    1.092548430592079 * x * y, 1.092548430592079 * y * z, 0.94617469575756 * z * z - 0.31539156525252,
    1.092548430592079 * x * z, 0.54627421529604 * (x * x - y * y)];
  const e = [0, 0, 0];
  for (let i = 0; i < 9; ++i) {
    const l = i === 0 ? 0 : i < 4 ? 1 : 2;
    for (let c = 0; c < 3; ++c) e[c] += A[l] * L[i][c] * Y[i];
  }
  return e;
};

const N = 400;
const normals = [];
for (let i = 0; i < N; ++i) {
  const z = 1 - (2 * i + 1) / N, r = Math.sqrt(1 - z * z), phi = i * Math.PI * (3 - Math.sqrt(5));
  normals.push([r * Math.cos(phi), z, r * Math.sin(phi)]);
}
const errors = (f, throughRoot) => {
  let sum = 0, count = 0, worst = 0;
  const pairs = normals.map(([x, y, z]) => {
    let nb = new core.Vector3(x, y, z);
    if (throughRoot) nb = core.Vector3.TransformNormal(nb, world).normalize();
    return [f(nb), shbakeE(x, y, z)];
  });
  for (const [, e] of pairs) for (const v of e) { sum += v; ++count; }
  const mean = sum / count;
  for (const [b, e] of pairs) for (let c = 0; c < 3; ++c) worst = Math.max(worst, Math.abs(b[c] - e[c]) / mean);
  return worst;
};

const ihdr = (view) => {
  const b = new Uint8Array(view.buffer, view.byteOffset, view.byteLength);
  const u32 = (o) => ((b[o] << 24) | (b[o + 1] << 16) | (b[o + 2] << 8) | b[o + 3]) >>> 0;
  if (u32(0) !== 0x89504e47 || String.fromCharCode(...b.slice(12, 16)) !== 'IHDR') return null;
  return [u32(16), u32(20), b[24], b[25]];
};
console.log(JSON.stringify({
  shError: errors(babylonE, true),
  mirrorControl: errors(babylonE, false),
  scaleControl: errors(scaledE, true),
  lodGenerationScale: captured.lodScale,
  mips: captured.data.map((faces) => faces.map(ihdr)),
}));
scene.dispose();
engine.dispose();
process.exit(0);  // nothing is left to do; do not wait for timers the loader left behind
