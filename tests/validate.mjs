// Validates glTF files with the Khronos glTF validator (npm gltf-validator)
// and exits non-zero when any file has an error (or cannot be read).
// Usage: node tests/validate.mjs FILE...   (prints one summary line per file)
// The validator is found through NODE_PATH or npm's global folder.
import { readFile } from 'node:fs/promises';
import { createRequire } from 'node:module';
import { execSync } from 'node:child_process';
import path from 'node:path';

const require = createRequire(import.meta.url);
let validator;
try {
  validator = require('gltf-validator');
} catch {
  const root = execSync('npm root -g', { encoding: 'utf8' }).trim();
  validator = require(path.join(root, 'gltf-validator'));
}

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error('usage: node validate.mjs FILE...');
  process.exit(2);
}
let failed = 0;
for (const file of files) {
  try {
    const bytes = new Uint8Array(await readFile(file));
    const dir = path.dirname(file);
    const report = await validator.validateBytes(bytes, {
      uri: file,
      maxIssues: 100,
      externalResourceFunction: (uri) =>
        readFile(path.resolve(dir, decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
    });
    const { numErrors, numWarnings, numInfos, numHints, messages } = report.issues;
    console.log(`${file}: ${numErrors} errors, ${numWarnings} warnings, ${numInfos} infos, ${numHints} hints`);
    for (const m of messages) if (m.severity === 0) console.log(`  ${m.code} ${m.pointer ?? ''}: ${m.message}`);
    if (numErrors > 0) failed++;
  } catch (e) {
    console.log(`${file}: cannot validate: ${e.message ?? e}`);
    failed++;
  }
}
process.exit(failed ? 1 : 0);
