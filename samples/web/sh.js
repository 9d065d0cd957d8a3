// shbake's SH conventions in JavaScript, for the web client: the basis
// (real orthonormal SH as polynomials in the world-frame direction, index
// i = l(l+1)+m, no Condon-Shortley phase) and the rotation of the lighting,
// ported from lib/src/core/sh.cpp and lib/src/core/rotation.cpp so that the
// page turns the light exactly as `shbake evaluate --rotate` does.

// cos and sin of an angle in degrees, exact at multiples of 90 degrees (as
// rotation.cpp), so that quarter turns permute coefficients without round-off.
function cosSinDegrees(deg) {
  const q = deg / 90;
  if (q === Math.round(q)) {
    const k = (((q % 4) + 4) % 4);
    return [[1, 0, -1, 0][k], [0, 1, 0, -1][k]];
  }
  const rad = (deg * Math.PI) / 180;
  return [Math.cos(rad), Math.sin(rad)];
}

// The 3x3 product a b.
export function multiply(a, b) {
  return a.map((row) => [0, 1, 2].map((j) => row[0] * b[0][j] + row[1] * b[1][j] + row[2] * b[2][j]));
}

// Right-handed rotation by `degrees` about +Y.
export function rotationY(degrees) {
  const [c, s] = cosSinDegrees(degrees);
  return [[c, 0, s], [0, 1, 0], [-s, 0, c]];
}

// R = Rz(roll) Rx(pitch) Ry(yaw), degrees: shbake's --rotate YAW,PITCH,ROLL.
export function rotationYawPitchRoll(yaw, pitch, roll) {
  let [c, s] = cosSinDegrees(pitch);
  const rx = [[1, 0, 0], [0, c, -s], [0, s, c]];
  [c, s] = cosSinDegrees(roll);
  const rz = [[c, -s, 0], [s, c, 0], [0, 0, 1]];
  return multiply(rz, multiply(rx, rotationY(yaw)));
}

export const shCount = (lmax) => (lmax + 1) * (lmax + 1);

// Y_i(x, y, z) for a unit direction, i = l(l+1)+m: Y_l0 = Q_l^0 and, for
// m > 0, Y_l+-m = sqrt(2) Q_l^m {Re, Im}((x + iy)^m), with sh.cpp's
// recurrences for Q_l^m = N_lm P_l^m / sin^m (no Condon-Shortley phase).
export function evalSH(lmax, x, y, z) {
  const out = new Float64Array(shCount(lmax));
  let qmm = 0.5 / Math.sqrt(Math.PI), re = 1, im = 0;
  const emit = (l, m, q) => {
    if (m === 0) {
      out[l * (l + 1)] = q;
      return;
    }
    out[l * (l + 1) + m] = Math.SQRT2 * q * re;
    out[l * (l + 1) - m] = Math.SQRT2 * q * im;
  };
  for (let m = 0; m <= lmax; ++m) {
    if (m > 0) {
      qmm *= Math.sqrt((2 * m + 1) / (2 * m));
      [re, im] = [re * x - im * y, re * y + im * x];
    }
    emit(m, m, qmm);
    if (m === lmax) break;
    let p2 = qmm, p1 = Math.sqrt(2 * m + 3) * z * qmm;
    emit(m + 1, m, p1);
    for (let l = m + 2; l <= lmax; ++l) {
      const l2 = l * l, m2 = m * m, lm1 = (l - 1) * (l - 1);
      const a = Math.sqrt((4 * l2 - 1) / (l2 - m2)), b = Math.sqrt((lm1 - m2) / (4 * lm1 - 1));
      [p2, p1] = [p1, a * (z * p1 - b * p2)];
      emit(l, m, p1);
    }
  }
  return out;
}

// n-point Gauss-Legendre nodes and weights on [-1, 1] (Newton's method, as math.cpp).
function gaussLegendre(n) {
  const xs = [], ws = [];
  const legendre = (x) => {
    let p0 = 1, p1 = x;
    for (let k = 2; k <= n; ++k) [p0, p1] = [p1, ((2 * k - 1) * x * p1 - (k - 1) * p0) / k];
    return [p1, (n * (x * p1 - p0)) / (x * x - 1)];
  };
  for (let i = 0; i < n; ++i) {
    let x = Math.cos((Math.PI * (i + 0.75)) / (n + 0.5));
    for (let it = 0; it < 100; ++it) {
      const [p, dp] = legendre(x);
      const dx = p / dp;
      x -= dx;
      if (Math.abs(dx) < 1e-15) break;
    }
    const [, dp] = legendre(x);
    xs.push(x);
    ws.push(2 / ((1 - x * x) * dp * dp));
  }
  return [xs, ws];
}

// The coefficients of the lighting turned by r, L'(w) = L(r^-1 w):
// L'_l = D_l L_l with D_l[a][b] = integral of Y_la(r s) Y_lb(s) ds, by the
// quadrature of rotation.cpp (Gauss-Legendre in z times a uniform rule in
// phi, exact for the degree-2l integrands). coefficients: one [R, G, B] per
// index i; returns a new array of the same shape.
export function rotateCoefficients(coefficients, lmax, r) {
  const identity = r.every((row, i) => row.every((v, j) => v === (i === j ? 1 : 0)));
  if (identity) return coefficients.map((c) => c.slice());
  const n = shCount(lmax), d = new Float64Array(n * n);  // only the band blocks are used
  const [zs, wz] = gaussLegendre(lmax + 1), nphi = 2 * lmax + 1;
  for (let i = 0; i < zs.length; ++i) {
    const st = Math.sqrt(Math.max(0, 1 - zs[i] * zs[i]));
    for (let j = 0; j < nphi; ++j) {
      const phi = (2 * Math.PI * j) / nphi;
      const s = [st * Math.cos(phi), st * Math.sin(phi), zs[i]];
      const rs = r.map((row) => row[0] * s[0] + row[1] * s[1] + row[2] * s[2]);
      const ys = evalSH(lmax, s[0], s[1], s[2]), yr = evalSH(lmax, rs[0], rs[1], rs[2]);
      const w = (wz[i] * 2 * Math.PI) / nphi;
      for (let l = 0; l <= lmax; ++l)
        for (let a = l * l; a < (l + 1) * (l + 1); ++a)
          for (let b = l * l; b < (l + 1) * (l + 1); ++b) d[a * n + b] += w * yr[a] * ys[b];
    }
  }
  const out = [];
  for (let l = 0; l <= lmax; ++l)
    for (let a = l * l; a < (l + 1) * (l + 1); ++a) {
      const c = [0, 0, 0];
      for (let b = l * l; b < (l + 1) * (l + 1); ++b)
        for (let k = 0; k < 3; ++k) c[k] += d[a * n + b] * coefficients[b][k];
      out.push(c);
    }
  return out;
}
