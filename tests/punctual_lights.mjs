// Reads the KHR_lights_punctual lights of a glTF with glTF-Transform
// (@gltf-transform/core + extensions, unchanged) and prints, as JSON, per
// light on a node of the default scene: its type, color, intensity, and the
// world direction toward it, -(world rotation of the node's -Z), the
// direction its light travels along being the node's -Z (the KHR spec).
// Usage: node tests/punctual_lights.mjs NPM_DIR FILE.glb
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [npmDir, file] = process.argv.slice(2);
const mod = (p) => import(pathToFileURL(path.join(npmDir, 'node_modules', p)).href);
const { NodeIO } = await mod('@gltf-transform/core/dist/index.js');
const { KHRLightsPunctual } = await mod('@gltf-transform/extensions/dist/index.js');

const io = new NodeIO().registerExtensions([KHRLightsPunctual]);
const doc = await io.read(file);
const out = [];
for (const scene of doc.getRoot().listScenes()) {
  scene.traverse((node) => {
    const light = node.getExtension('KHR_lights_punctual');
    if (!light) return;
    const m = node.getWorldMatrix();  // column-major 4x4
    const toward = [m[8], m[9], m[10]];  // the world image of +Z = -(image of -Z)
    const len = Math.hypot(...toward);
    out.push({ type: light.getType(), color: light.getColor(), intensity: light.getIntensity(),
      direction: toward.map((v) => v / len) });
  });
}
console.log(JSON.stringify(out));
