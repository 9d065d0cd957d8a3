// The web client (samples/web) in Debian's headless Chromium against
// `shbake evaluate` (issue 18): Suzanne baked with shadowed transfer, lit by
// the studio probe's SH, one fixed view and light turn, rendered by both at
// the same size with the same sRGB output; the page's screenshot must match
// the evaluate PNG. Negative control: the page reading the coefficients in
// the wrong order (m reversed within each band) must fail the same
// comparison. Exits 77 (ctest SKIP_RETURN_CODE) when Chromium or
// tests/npm/node_modules is absent.
// Usage: node web_client.mjs --shbake BIN --samples DIR --npm DIR --web DIR --tmp DIR [--chromium PATH]
import { execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { readPng } from './png.mjs';

const arg = (name, fallback) => {
  const i = process.argv.indexOf(`--${name}`);
  if (i >= 0 && i + 1 < process.argv.length) return process.argv[i + 1];
  if (fallback === undefined) {
    console.error(`web_client.mjs: --${name} is required`);
    process.exit(2);
  }
  return fallback;
};
const shbake = arg('shbake'), samples = arg('samples'), npm = arg('npm'), web = arg('web'), tmp = arg('tmp');
const chromium = arg('chromium', '/usr/bin/chromium');
const SKIP = 77;
for (const [what, p] of [['Chromium', chromium], ['three (npm ci --prefix tests/npm)', path.join(npm, 'node_modules', 'three')],
  ['puppeteer-core (npm ci --prefix tests/npm)', path.join(npm, 'node_modules', 'puppeteer-core')]])
  if (!existsSync(p)) {
    console.log(`SKIP: ${what} is not installed (${p}); scripts/install-deps.sh installs it`);
    process.exit(SKIP);
  }
const { default: puppeteer } = await import(pathToFileURL(path.join(npm, 'node_modules', 'puppeteer-core', 'lib', 'esm', 'puppeteer', 'puppeteer-core.js')).href);
const { build } = await import(pathToFileURL(path.join(web, 'build.mjs')).href);
const { serve } = await import(pathToFileURL(path.join(web, 'serve.mjs')).href);

const start = Date.now();
const seconds = () => ((Date.now() - start) / 1000).toFixed(2);
const dir = path.join(tmp, 'web_client');
rmSync(dir, { recursive: true, force: true });
mkdirSync(dir, { recursive: true });
const site = path.join(dir, 'site');
const run = (...args) => execFileSync(shbake, ['-q', ...args], { stdio: ['ignore', 'inherit', 'inherit'] });

// The bake: shadowed transfer at lmax 4 (7 VEC4 attributes); 32 rays a
// vertex are noisy, but both renderers shade the same noisy transfer.
const mesh = path.join(site, 'suzanne-prt.glb');
build(site, path.join(npm, 'node_modules', 'three'));
run('prt', path.join(samples, 'suzanne-draco.glb'), '--transfer', 'shadowed', '--lmax', '4', '--rays', '32', '-o', mesh);
// The lighting, at a fifth of the studio's radiance so that few pixels
// clip at 1 (clipped pixels would agree whatever the coefficients): an
// lmax 4 shbake-sh/1 file, and the lmax 2 file with its --preset threejs
// twin (the fifth as the LightProbe's intensity).
const dim = 0.2;
const scaled = (file, out) => {
  const j = JSON.parse(readFileSync(file, 'utf8'));
  j.coefficients = j.coefficients.map((c) => c.map((v) => v * dim));
  writeFileSync(out, JSON.stringify(j));
};
run('project', path.join(samples, 'studio.exr'), '--lmax', '4', '-o', path.join(dir, 'studio4.json'));
scaled(path.join(dir, 'studio4.json'), path.join(site, 'light4.json'));
run('project', path.join(samples, 'studio.exr'), '--lmax', '2', '-o', path.join(dir, 'studio2.json'));
scaled(path.join(dir, 'studio2.json'), path.join(site, 'light2.json'));
run('project', path.join(samples, 'studio.exr'), '--preset', 'threejs', '-o', path.join(dir, 'three.json'));
const preset = JSON.parse(readFileSync(path.join(dir, 'three.json'), 'utf8'));
preset.object.intensity = dim;
writeFileSync(path.join(site, 'light2-three.json'), JSON.stringify(preset));

// One view: the camera and light turned off their axes so that every
// band's rotation matters; a flat background.
const view = { samples: '4', size: '256x256', yaw: '30', pitch: '20', fov: '40', rotate: '40,25,-15', background: '0.1,0.1,0.1' };
const evaluate = (light, out) => {
  run('evaluate', mesh, '--light', path.join(site, light), '--size', view.size, '--yaw', view.yaw, '--pitch', view.pitch,
    '--fov', view.fov, '--samples', view.samples, '--rotate', view.rotate, '--background', view.background, '-o', out);
  return readPng(readFileSync(out), out);
};
const reference4 = evaluate('light4.json', path.join(dir, 'evaluate4.png'));
const reference2 = evaluate('light2.json', path.join(dir, 'evaluate2.png'));
console.log(`${seconds()} s: baked, projected and rendered by shbake evaluate`);

// Per-channel differences of two 8-bit sRGB images: their mean and 99th percentile.
function compare(a, b) {
  if (a.width !== b.width || a.height !== b.height) throw new Error(`sizes differ: ${a.width}x${a.height} and ${b.width}x${b.height}`);
  const d = Array.from(a.rgb, (v, i) => Math.abs(v - b.rgb[i])).sort((x, y) => x - y);
  return { mean: d.reduce((s, v) => s + v, 0) / d.length, p99: d[Math.floor(0.99 * (d.length - 1))], max: d[d.length - 1] };
}
// The thresholds, in 8-bit sRGB steps: both renderers shade the same
// per-vertex t in float and interpolate it the same way, so inside the mesh
// they differ by 8-bit rounding (at most 1; with one sample a pixel the mean
// is 0.05 and the 99th percentile 1); at edges SwiftShader's and llvmpipe's
// 4x multisampling cover a pixel differently (about 2% of the pixels differ
// by more than 1), hence a percentile, not the maximum. A wrong coefficient
// order or light rotation gives a mean of 8 to 10 and a p99 near 100.
const kMeanLimit = 0.5, kP99Limit = 3;
const passes = (c) => c.mean <= kMeanLimit && c.p99 <= kP99Limit;

const server = await serve(site);
const base = `http://127.0.0.1:${server.address().port}/index.html`;
// Software WebGL: ANGLE on SwiftShader (Chromium has no GPU here).
const browser = await puppeteer.launch({
  executablePath: chromium,
  headless: true,
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--disable-gpu-compositing'],
});
console.log(`${seconds()} s: ${await browser.version()} started`);
let failed = 0, passed = 0;
const check = (ok, what) => {
  console.log(`${ok ? 'ok' : 'FAILED'}: ${what}`);
  ok ? ++passed : ++failed;
};
try {
  const shoot = async (params, out) => {
    const page = await browser.newPage();
    await page.setViewport({ width: 300, height: 300, deviceScaleFactor: 1 });
    const query = new URLSearchParams({ ...view, ...params, ui: '0' });
    await page.goto(`${base}?${query}`);
    await page.waitForFunction(() => document.body.dataset.state !== 'loading', { timeout: 20000 });
    const state = await page.evaluate(() => [document.body.dataset.state, document.getElementById('status').textContent]);
    if (state[0] !== 'ready') throw new Error(`page ${query}: ${state[1]}`);
    const bytes = await (await page.$('canvas')).screenshot({ path: out });
    await page.close();
    return { image: readPng(Buffer.from(bytes), out), summary: state[1] };
  };
  const cases = [
    ['shbake-sh/1 lmax 4', { mesh: 'suzanne-prt.glb', light: 'light4.json' }, reference4, true],
    ['--preset threejs (lmax 2 lighting)', { mesh: 'suzanne-prt.glb', light: 'light2-three.json' }, reference2, true],
    ['negative control, m reversed', { mesh: 'suzanne-prt.glb', light: 'light4.json', order: 'm-reversed' }, reference4, false],
  ];
  for (const [name, params, reference, shouldPass] of cases) {
    const { image, summary } = await shoot(params, path.join(dir, `page-${params.light}-${params.order ?? 'shbake'}.png`));
    const c = compare(image, reference);
    console.log(`${seconds()} s: ${name}: ${summary}: mean |diff| ${c.mean.toFixed(3)}, p99 ${c.p99}, max ${c.max} (8-bit sRGB steps)`);
    check(passes(c) === shouldPass, `${name} ${shouldPass ? 'matches' : 'differs from'} shbake evaluate (mean <= ${kMeanLimit}, p99 <= ${kP99Limit})`);
  }
} finally {
  await browser.close();
  server.close();
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
