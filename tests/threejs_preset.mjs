// Loads a `shbake project --preset threejs` file with three.js's own code,
// unchanged: THREE.ObjectLoader().parse() (a LightProbe) and
// SphericalHarmonics3.fromArray() on its object.sh, and prints, as JSON, the
// irradiance getIrradianceAt() gives at each normal of NORMALS (a JSON array
// of [x, y, z]), from both (they must agree).
// Usage: node tests/threejs_preset.mjs THREE_DIR PRESET.json NORMALS.json
import { readFileSync } from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [threeDir, presetFile, normalsFile] = process.argv.slice(2);
const THREE = await import(pathToFileURL(path.join(threeDir, 'build', 'three.module.js')).href);
const json = JSON.parse(readFileSync(presetFile, 'utf8'));
const probe = new THREE.ObjectLoader().parse(json);
if (!probe.isLightProbe) throw new Error(`ObjectLoader made a ${probe.type}, not a LightProbe`);
const sh = new THREE.SphericalHarmonics3().fromArray(json.object.sh);
const out = [];
for (const [x, y, z] of JSON.parse(readFileSync(normalsFile, 'utf8'))) {
  const n = new THREE.Vector3(x, y, z);
  const a = probe.sh.getIrradianceAt(n, new THREE.Vector3()).multiplyScalar(probe.intensity);
  const b = sh.getIrradianceAt(n, new THREE.Vector3());
  if (a.distanceTo(b) !== 0) throw new Error('ObjectLoader and fromArray disagree');
  out.push([a.x, a.y, a.z]);
}
console.log(JSON.stringify(out));
