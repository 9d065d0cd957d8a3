// The web client (samples/web) in Debian's headless Chromium against
// `shbake evaluate` (issue 18): Suzanne baked with shadowed transfer, lit by
// the studio probe's SH, one fixed view and light turn, rendered by both at
// the same size with the same sRGB output; the page's screenshot must match
// the evaluate PNG. Negative control: the page reading the coefficients in
// the wrong order (m reversed within each band) must fail the same
// comparison. Exits 77 (ctest SKIP_RETURN_CODE) when Chromium or
// tests/npm/node_modules is absent.
// Usage: node web_client.mjs --shbake BIN --samples DIR --npm DIR --web DIR --tmp DIR [--chromium PATH]
import { spawn } from 'node:child_process';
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
const run = (...args) =>
  new Promise((resolve, reject) => {
    const child = spawn(shbake, ['-q', ...args], { stdio: ['ignore', 'inherit', 'inherit'] });
    child.on('error', reject);
    child.on('exit', (code, signal) => (code === 0 ? resolve() : reject(new Error(`shbake ${args.join(' ')}: exit ${code ?? signal}`))));
  });

// Software WebGL: ANGLE on SwiftShader (Chromium has no GPU here). Chromium
// starts while shbake bakes and renders (the steps that do not depend on
// each other run at once).
const launched = puppeteer.launch({
  executablePath: chromium,
  headless: true,
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--disable-gpu-compositing'],
});
launched.catch(() => {});  // awaited below; a failed launch fails there

// The bake: shadowed transfer at lmax 4 (7 VEC4 attributes); 32 rays a
// vertex are noisy, but both renderers shade the same noisy transfer. And
// the compact bake of a web pipeline: interreflected (RGB) transfer at
// lmax 2 (9 attributes), normalised SHORT (its scale and offset in the
// extras), in EXT_meshopt_compression.
const compact = 'suzanne-prt-rgb-short-meshopt.glb';
const suzanne = path.join(samples, 'suzanne-draco.glb'), studio = path.join(samples, 'studio.exr');
build(site, path.join(npm, 'node_modules', 'three'));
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
// One view: the camera and light turned off their axes so that every
// band's rotation matters; a flat background. One sample a pixel for the
// tight comparisons; the three.js preset case (with the compact bake)
// renders with 4 (the default of both), through the page's multisampled
// scene-linear target.
const view = { size: '256x256', yaw: '30', pitch: '20', fov: '40', rotate: '40,25,-15', background: '0.1,0.1,0.1' };
const evaluate = (glb, light, samples, out, ...more) =>
  run('evaluate', path.join(site, glb), '--light', path.join(site, light), '--size', view.size, '--yaw', view.yaw, '--pitch', view.pitch,
    '--fov', view.fov, '--samples', samples, '--rotate', view.rotate, '--background', view.background, '-o', out, ...more);
const png = (file) => readPng(readFileSync(file), file);
let reference4, turned4, reference2;
try {
  await Promise.all([
    run('prt', suzanne, '--transfer', 'shadowed', '--lmax', '4', '--rays', '32', '-o', path.join(site, 'suzanne-prt.glb')),
    run('prt', suzanne, '--transfer', 'interreflected', '--bounces', '2', '--lmax', '2', '--rays', '16', '--quantize', 'short',
      '--compress', 'meshopt', '-o', path.join(site, compact)),
    run('project', studio, '--lmax', '4', '-o', path.join(dir, 'studio4.json')),
    run('project', studio, '--lmax', '2', '-o', path.join(dir, 'studio2.json')),
    run('project', studio, '--preset', 'threejs', '-o', path.join(dir, 'three.json')),
  ]);
  scaled(path.join(dir, 'studio4.json'), path.join(site, 'light4.json'));
  scaled(path.join(dir, 'studio2.json'), path.join(site, 'light2.json'));
  const preset = JSON.parse(readFileSync(path.join(dir, 'three.json'), 'utf8'));
  preset.object.intensity = dim;
  writeFileSync(path.join(site, 'light2-three.json'), JSON.stringify(preset));
  // A light turntable of 4 frames: frame k turns the light by Ry(90 k) R, R
  // of --rotate; frame 0 is the fixed view, frame 1 what the page's
  // light-turn slider at 90 degrees shows (the forward pipeline, as the page draws).
  await Promise.all([
    evaluate('suzanne-prt.glb', 'light4.json', '1', path.join(dir, 'evaluate4_%d.png'), '--frames', '4', '--pipeline', 'forward'),
    evaluate(compact, 'light2.json', '4', path.join(dir, 'evaluate2.png')),
  ]);
  reference4 = png(path.join(dir, 'evaluate4_0.png')), turned4 = png(path.join(dir, 'evaluate4_1.png'));
  reference2 = png(path.join(dir, 'evaluate2.png'));
} catch (e) {
  await launched.then((b) => b.close(), () => {});
  throw e;
}
console.log(`${seconds()} s: baked, projected and rendered by shbake evaluate`);

// Per-channel differences of two 8-bit sRGB images: their mean, 99th percentile and maximum.
function compare(a, b) {
  if (a.width !== b.width || a.height !== b.height) throw new Error(`sizes differ: ${a.width}x${a.height} and ${b.width}x${b.height}`);
  const d = Array.from(a.rgb, (v, i) => Math.abs(v - b.rgb[i])).sort((x, y) => x - y);
  return { mean: d.reduce((s, v) => s + v, 0) / d.length, p99: d[Math.floor(0.99 * (d.length - 1))], max: d[d.length - 1] };
}
// The thresholds, in 8-bit sRGB steps. Both renderers shade the same
// per-vertex t in float and interpolate it the same way: with one sample a
// pixel they differ by 8-bit rounding (at most 1; measured mean 0.05, p99 1)
// but for a few dozen silhouette pixels that the two rasterisers' tie rules
// give to different triangles (hence a percentile, not the maximum). With 4
// samples SwiftShader's and llvmpipe's multisampling also cover edge pixels
// differently (about 1.6% of the pixels then differ by more than 1). A wrong
// coefficient order or light rotation gives a mean of 8 to 10, a p99 near 100.
const limits = { 1: { mean: 0.2, p99: 1 }, 4: { mean: 0.5, p99: 3 } };

const browser = await launched;
const server = await serve(site);
const base = `http://127.0.0.1:${server.address().port}/index.html`;
console.log(`${seconds()} s: ${await browser.version()} started`);
let failed = 0, passed = 0;
try {
  const page = (await browser.pages())[0] ?? (await browser.newPage());
  await page.setViewport({ width: 300, height: 300, deviceScaleFactor: 1 });
  // Loads the page, screenshots its canvas, then for each turn of `turns`
  // moves the light-turn slider there and screenshots again.
  const shoot = async (params, out, turns = []) => {
    const query = new URLSearchParams({ ...view, ...params, ui: '0' });
    await page.goto(`${base}?${query}`);
    await page.waitForFunction(() => document.body.dataset.state !== 'loading', { timeout: 60000 });
    const [state, summary] = await page.evaluate(() => [document.body.dataset.state, document.getElementById('status').textContent]);
    if (state !== 'ready') throw new Error(`page ${query}: ${summary}`);
    const canvas = await page.$('canvas');
    const images = [readPng(Buffer.from(await canvas.screenshot({ path: `${out}.png` })), `${out}.png`)];
    for (const degrees of turns) {
      await page.evaluate((d) => {
        const slider = document.getElementById('turn');
        slider.value = String(d);
        slider.dispatchEvent(new Event('input'));
        return new Promise((done) => requestAnimationFrame(() => requestAnimationFrame(done)));
      }, degrees);
      const file = `${out}-turn${degrees}.png`;
      images.push(readPng(Buffer.from(await canvas.screenshot({ path: file })), file));
    }
    return { images, summary };
  };
  const check = (name, summary, image, reference, samples, shouldMatch) => {
    const c = compare(image, reference), limit = limits[samples];
    const matches = c.mean <= limit.mean && c.p99 <= limit.p99;
    console.log(`${seconds()} s: ${name}, ${samples} sample(s): ${summary}: mean |diff| ${c.mean.toFixed(3)}, p99 ${c.p99}, max ${c.max} (8-bit sRGB steps)`);
    const ok = matches === shouldMatch;
    console.log(`${ok ? 'ok' : 'FAILED'}: ${name} ${shouldMatch ? 'matches' : 'differs from'} shbake evaluate (match: mean <= ${limit.mean}, p99 <= ${limit.p99})`);
    ok ? ++passed : ++failed;
  };
  let r = await shoot({ light: 'light4.json', samples: '1' }, path.join(dir, 'page4'), [90]);
  check('shbake-sh/1 lmax 4', r.summary, r.images[0], reference4, 1, true);
  check('light turned 90 degrees by the slider (evaluate --frames 4, frame 1)', r.summary, r.images[1], turned4, 1, true);
  r = await shoot({ light: 'light4.json', samples: '1', order: 'm-reversed' }, path.join(dir, 'page4-m-reversed'));
  check('negative control: coefficients read with m reversed', r.summary, r.images[0], reference4, 1, false);
  r = await shoot({ mesh: compact, light: 'light2-three.json', samples: '4' }, path.join(dir, 'page2-three'));
  check('--preset threejs (lmax 2 lighting), RGB transfer, prt --quantize short --compress meshopt', r.summary, r.images[0], reference2, 4, true);
} finally {
  await browser.close();
  server.close();
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed ? 1 : 0);
