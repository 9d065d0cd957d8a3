// Assembles the web client into a folder: the page, its modules and the
// three.js files it imports, copied from the npm package (tests/npm pins
// three), and any mesh or lighting files named after the folder.
// Usage: node samples/web/build.mjs OUT_DIR [--three DIR] [FILE...]
//   --three DIR: the three package (default: tests/npm/node_modules/three)
import { cpSync, existsSync, mkdirSync, readFileSync } from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
// The files of the three package the page loads: the module build, the
// glTF loader with the two utilities it imports, and meshoptimizer's decoder.
export const threeFiles = [
  'LICENSE',
  'build/three.module.js',
  'build/three.core.js',
  'examples/jsm/loaders/GLTFLoader.js',
  'examples/jsm/utils/BufferGeometryUtils.js',
  'examples/jsm/utils/SkeletonUtils.js',
  'examples/jsm/libs/meshopt_decoder.module.js',
];
const pageFiles = ['index.html', 'prt.js', 'sh.js'];

export function build(out, threeDir, files = []) {
  const pkg = path.join(threeDir, 'package.json');
  if (!existsSync(pkg)) throw new Error(`${threeDir}: no three package (run npm ci --prefix tests/npm)`);
  mkdirSync(out, { recursive: true });
  for (const f of pageFiles) cpSync(path.join(here, f), path.join(out, f));
  for (const f of threeFiles) {
    mkdirSync(path.dirname(path.join(out, 'three', f)), { recursive: true });
    cpSync(path.join(threeDir, f), path.join(out, 'three', f));
  }
  for (const f of files) cpSync(f, path.join(out, path.basename(f)));
  return JSON.parse(readFileSync(pkg, 'utf8')).version;
}

if (process.argv[1] && path.resolve(process.argv[1]) === fileURLToPath(import.meta.url)) {
  const args = process.argv.slice(2);
  let threeDir = path.join(here, '..', '..', 'tests', 'npm', 'node_modules', 'three');
  const i = args.indexOf('--three');
  if (i >= 0) [threeDir] = args.splice(i, 2).slice(1);
  const [out, ...files] = args;
  if (!out || !threeDir) {
    console.error('usage: node build.mjs OUT_DIR [--three DIR] [FILE...]');
    process.exit(2);
  }
  try {
    const version = build(out, threeDir, files);
    console.log(`${out}: page with three ${version}${files.length ? `, ${files.map((f) => path.basename(f)).join(', ')}` : ''}`);
  } catch (e) {
    console.error(`build.mjs: ${e.message}`);
    process.exit(1);
  }
}
