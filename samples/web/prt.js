// shbake's web client: a glTF baked by `shbake prt` rendered with three.js
// under SH lighting from `shbake project` (or its --preset threejs file),
// with diffuse PRT in a ShaderMaterial: B = albedo * sum_i L_i T_i
// (shbake-prt(1), shbake-evaluate(1)). Its camera, light rotation, colour
// output and background follow `shbake evaluate`, so that the two render the
// same image (tests/web/web_client.mjs compares them).
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';
import { multiply, rotateCoefficients, rotationY, rotationYawPitchRoll, shCount } from './sh.js';

const kFloat = 5126, kShort = 5122, kByte = 5120;

// Page parameters (the query string): the names and defaults of shbake evaluate's options.
export function parseParameters(search) {
  const q = new URLSearchParams(search);
  const numbers = (name, text, count) => {
    const v = text.split(',').map(Number);
    if (v.length !== count || v.some((x) => !Number.isFinite(x))) throw new Error(`${name}: ${count} numbers, not '${text}'`);
    return v;
  };
  const number = (name, fallback) => (q.has(name) ? numbers(name, q.get(name), 1)[0] : fallback);
  const size = (q.get('size') ?? '512x512').split('x').map(Number);
  if (size.length !== 2 || !size.every((v) => Number.isInteger(v) && v >= 1 && v <= 16384)) throw new Error(`size: WxH, not '${q.get('size')}'`);
  const samples = number('samples', 4);
  if (samples !== 1 && samples !== 4) throw new Error(`samples: 1 or 4, not '${q.get('samples')}'`);
  const order = q.get('order') ?? 'shbake';
  if (order !== 'shbake' && order !== 'm-reversed') throw new Error(`order: shbake or m-reversed, not '${order}'`);
  return {
    mesh: q.get('mesh') ?? 'suzanne-prt.glb',
    light: q.get('light') ?? 'studio.sh.json',
    width: size[0],
    height: size[1],
    yaw: number('yaw', 0),
    pitch: number('pitch', 15),
    fov: number('fov', 40),
    distance: number('distance', 0),
    samples,  // 4: WebGL's multisampling (antialias), 1: none
    rotate: q.has('rotate') ? numbers('rotate', q.get('rotate'), 3) : [0, 0, 0],
    background: q.has('background') ? numbers('background', q.get('background'), 3) : [0.18, 0.18, 0.18],
    // m-reversed reads coefficient l(l+1)-m where l(l+1)+m is meant: a wrong
    // coefficient order, for the test's negative control.
    order,
    // Stops: the image times 2^exposure before the sRGB encoding (shbake
    // evaluate has none: 0, the default, is its image).
    exposure: number('exposure', 0),
    ui: q.get('ui') !== '0',
  };
}

// The lighting: radiance coefficients, one [R, G, B] per index i, and lmax.
// Reads shbake-sh/1 (any lmax) and the three.js preset (a LightProbe for
// THREE.ObjectLoader, lmax 2).
export function readLighting(json, file, order) {
  let lmax, coefficients;
  if (json.schema === 'shbake-sh/1') {
    if (json.quantity !== 'radiance') throw new Error(`${file}: holds ${json.quantity} coefficients; the page needs radiance (shbake project's default)`);
    if (Array.isArray(json.lights) && json.lights.length > 0)
      throw new Error(`${file}: has ${json.lights.length} directional light(s) (--sun); the page renders SH lighting only`);
    lmax = json.lmax;
    coefficients = json.coefficients;
  } else if (json.object?.type === 'LightProbe') {
    const probe = new THREE.ObjectLoader().parse(json);  // three's own reader of the preset
    lmax = 2;
    coefficients = probe.sh.coefficients.map((v) => [v.x, v.y, v.z].map((c) => c * probe.intensity));
  } else {
    throw new Error(`${file}: neither shbake-sh/1 nor a three.js LightProbe`);
  }
  if (!Number.isInteger(lmax) || lmax < 0 || !Array.isArray(coefficients) || coefficients.length !== shCount(lmax) ||
      !coefficients.every((c) => Array.isArray(c) && c.length === 3 && c.every(Number.isFinite)))
    throw new Error(`${file}: lmax ${lmax} needs ${shCount(lmax)} [R, G, B] coefficients`);
  if (order === 'm-reversed')
    coefficients = coefficients.map((_, i) => {
      const l = Math.floor(Math.sqrt(i)), m = i - l * (l + 1);
      return coefficients[l * (l + 1) - m];
    });
  return { lmax, coefficients };
}

// The "shbake-prt/N" conventions of a primitive: its extras' shbake member or
// its extras, else the asset's (as lib/src/mesh/transfer_format.cpp).
function transferConventions(extras) {
  const ok = (c) => c && typeof c === 'object' && /^shbake-prt\/[1-9][0-9]*$/.test(c.schema ?? '');
  if (!extras || typeof extras !== 'object') return null;
  if (ok(extras.shbake)) return extras.shbake;
  return ok(extras) ? extras : null;
}

// What the shader needs of one primitive's transfer: lmax, channels and, per
// _PRT_ attribute a, coefficient = offset[a] + scale[a] * value, value the
// attribute's (normalised) components.
function transferLayout(mesh, gltf) {
  const { meshes, primitives } = gltf.parser.associations.get(mesh) ?? {};
  const json = gltf.parser.json;
  const prim = json.meshes?.[meshes]?.primitives?.[primitives];
  const where = `mesh ${meshes} primitive ${primitives}`;
  const c = transferConventions(prim?.extras) ?? transferConventions(json.asset?.extras);
  // three's GLTFLoader lowercases custom attribute names: _PRT_0 arrives as _prt_0.
  const names = Object.keys(mesh.geometry.attributes).filter((n) => /^_prt_[0-9]+$/.test(n));
  if (!c) {
    if (names.length) throw new Error(`${where}: _PRT_ attributes without shbake-prt conventions`);
    return null;
  }
  if ((c.encoding ?? 'vertex-attributes') !== 'vertex-attributes')
    throw new Error(`${where}: transfer encoding ${c.encoding}; the page renders vertex-attribute (diffuse) transfer only`);
  const channels = Array.isArray(c.channels) ? c.channels.length : c.channels;
  if (!Number.isInteger(c.lmax) || (channels !== 1 && channels !== 3)) throw new Error(`${where}: transfer conventions without lmax or 1 or 3 channels`);
  const k = Math.ceil(shCount(c.lmax) / 4), count = channels * k;
  for (let a = 0; a < count; ++a) {
    const attr = mesh.geometry.attributes[`_prt_${a}`];
    if (!attr || attr.itemSize !== 4) throw new Error(`${where}: _PRT_${a} is missing or not VEC4 (lmax ${c.lmax}, ${channels} channel(s) need ${count})`);
  }
  if (names.length !== count) throw new Error(`${where}: ${names.length} _PRT_ attributes, lmax ${c.lmax} with ${channels} channel(s) needs ${count}`);
  const scale = [], offset = [];
  const qz = c.quantization;
  for (let a = 0; a < count; ++a) {
    const accessor = json.accessors[prim.attributes[`_PRT_${a}`]];
    if (qz) {
      if (accessor.componentType !== qz.componentType || (qz.componentType !== kShort && qz.componentType !== kByte))
        throw new Error(`${where}: _PRT_${a}'s component type ${accessor.componentType} is not its quantization's ${qz.componentType}`);
      scale.push(new THREE.Vector4(...qz.scale[a]));
      offset.push(new THREE.Vector4(...qz.offset[a]));
    } else {
      if (accessor.componentType !== kFloat && !accessor.normalized) throw new Error(`${where}: _PRT_${a} is neither FLOAT nor normalized`);
      scale.push(new THREE.Vector4(1, 1, 1, 1));  // FLOAT, or normalized without a quantization member: the values as they are
      offset.push(new THREE.Vector4(0, 0, 0, 0));
    }
  }
  return { lmax: c.lmax, channels, k, count, scale, offset, mode: c.mode ?? 'transfer' };
}

// The diffuse colour shbake bakes and renders with: base colour factor times
// (1 - metallic) times the base colour texture (sRGB-decoded by three).
function albedoUniforms(material) {
  const m = Array.isArray(material) ? material[0] : material;
  return {
    uAlbedo: { value: new THREE.Color().copy(m.color ?? new THREE.Color(1, 1, 1)).multiplyScalar(1 - (m.metalness ?? 0)) },
    uMap: { value: m.map ?? null },
  };
}

const fragmentOutput = /* glsl */ `
  #ifdef USE_ALBEDO_MAP
    albedo *= texture2D(uMap, vUv).rgb;
  #endif
  gl_FragColor = vec4(radiance * albedo, 1.0);
  #include <tonemapping_fragment>
  #include <colorspace_fragment>
`;

// PRT: t = sum_i L_i T_i per vertex (t is linear in T, so interpolating t
// is interpolating T, as shbake evaluate does); the fragment multiplies by
// the albedo. uL[c * k + j] holds lighting coefficients 4j..4j+3 of channel c.
function prtMaterial(layout, albedo) {
  const { k, count, channels } = layout;
  const attributes = [], sums = ['', '', ''];
  for (let a = 0; a < count; ++a) attributes.push(`attribute vec4 _prt_${a};`);
  for (let c = 0; c < 3; ++c)
    for (let j = 0; j < k; ++j) {
      const a = channels === 3 ? c * k + j : j;
      sums[c] += ` + dot(uL[${c * k + j}], uOffset[${a}] + uScale[${a}] * _prt_${a})`;
    }
  return new THREE.ShaderMaterial({
    uniforms: {
      uL: { value: Array.from({ length: 3 * k }, () => new THREE.Vector4()) },
      uScale: { value: layout.scale },
      uOffset: { value: layout.offset },
      ...albedo,
    },
    defines: albedo.uMap.value ? { USE_ALBEDO_MAP: '' } : {},
    side: THREE.DoubleSide,
    vertexShader: /* glsl */ `
      ${attributes.join('\n')}
      uniform vec4 uL[${3 * k}];
      uniform vec4 uScale[${count}];
      uniform vec4 uOffset[${count}];
      varying vec3 vT;
      varying vec2 vUv;
      void main() {
        vT = vec3(0.0${sums[0]}, 0.0${sums[1]}, 0.0${sums[2]});
        vUv = uv;
        gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0);
      }`,
    fragmentShader: /* glsl */ `
      uniform vec3 uAlbedo;
      uniform sampler2D uMap;
      varying vec3 vT;
      varying vec2 vUv;
      void main() {
        vec3 radiance = vT, albedo = uAlbedo;
        ${fragmentOutput}
      }`,
  });
}

// The camera of shbake evaluate's framing (render_camera.cpp frameBounds):
// it looks at the centre of the bounding box from the direction
// (cos p sin y, sin p, cos p cos y), rotation Ry(yaw) Rx(-pitch), at the
// distance that fits the bounding sphere in the narrower field of view.
export function frameBounds(box, p, aspect) {
  const c = box.getCenter(new THREE.Vector3());
  let r = 0.5 * box.getSize(new THREE.Vector3()).length();
  if (!(r > 0) || !Number.isFinite(r)) r = 1;
  const yfov = (p.fov * Math.PI) / 180;
  const fov = Math.min(yfov, 2 * Math.atan(aspect * Math.tan(yfov / 2)));
  const d = p.distance > 0 ? p.distance : r / Math.sin(fov / 2);
  const near = Math.max(d - 1.01 * r, 1e-3 * d, 1e-4 * r), far = d + 1.01 * r;
  const camera = new THREE.PerspectiveCamera(p.fov, aspect, near, far);
  camera.rotation.set((-p.pitch * Math.PI) / 180, (p.yaw * Math.PI) / 180, 0, 'YXZ');  // Ry(yaw) Rx(-pitch)
  const back = new THREE.Vector3(0, 0, 1).applyEuler(camera.rotation);
  camera.position.copy(c).addScaledVector(back, d);
  camera.updateMatrixWorld();
  return camera;
}

// Loads the page's mesh and lighting and returns { renderer, turn(deg), summary }:
// turn renders the lighting turned by Ry(deg) R, R the --rotate of the
// parameters (a light turntable of shbake evaluate).
export async function createViewer(canvas, p, baseUrl) {
  const url = (f) => new URL(f, baseUrl).href;
  const lightFile = p.light;
  const response = await fetch(url(lightFile));
  if (!response.ok) throw new Error(`${lightFile}: HTTP ${response.status}`);
  const json = await response.json().catch((e) => { throw new Error(`${lightFile}: not JSON (${e.message})`); });
  const light = readLighting(json, lightFile, p.order);
  // EXT_meshopt_compression: what `shbake prt --compress meshopt` writes.
  const gltf = await new GLTFLoader().setMeshoptDecoder(MeshoptDecoder).loadAsync(url(p.mesh));

  const prt = [];
  gltf.scene.traverse((o) => {
    if (!o.isMesh) return;
    const layout = transferLayout(o, gltf);
    if (!layout) throw new Error(`${p.mesh}: mesh '${o.name}' has no transfer (bake it with shbake prt)`);
    o.material = prtMaterial(layout, albedoUniforms(o.material));
    prt.push({ mesh: o, layout });
  });
  if (!prt.length) throw new Error(`${p.mesh}: no triangles in the default scene`);

  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  // position, normal and uv besides the transfer: RGB transfer above lmax 2
  // (3 x 7 attributes at lmax 4) outgrows WebGL's usual 16.
  for (const { layout } of prt)
    if (layout.count + 3 > renderer.capabilities.maxAttributes)
      throw new Error(`${p.mesh}: ${layout.count} _PRT_ attributes (lmax ${layout.lmax}, ${layout.channels} channel(s)) and 3 others exceed this WebGL's ${renderer.capabilities.maxAttributes} vertex attributes`);
  renderer.setPixelRatio(1);
  renderer.setSize(p.width, p.height, false);
  renderer.outputColorSpace = THREE.SRGBColorSpace;  // the sRGB piecewise curve, as the OCIO display transform of shbake evaluate
  renderer.toneMapping = THREE.NoToneMapping;
  renderer.setClearColor(new THREE.Color().setRGB(...p.background, THREE.LinearSRGBColorSpace), 1);
  // The scene renders into a scene-linear, multisampled target, resolved in
  // linear light as shbake evaluate's float framebuffer is (the canvas's own
  // antialias would average sRGB-encoded values at edges); one pass then
  // copies it to the canvas through the sRGB encoding.
  const target = new THREE.WebGLRenderTarget(p.width, p.height, { type: THREE.HalfFloatType, samples: p.samples > 1 ? p.samples : 0 });
  const output = new THREE.Mesh(new THREE.PlaneGeometry(2, 2), new THREE.ShaderMaterial({
    uniforms: { uImage: { value: target.texture }, uExposure: { value: 2 ** p.exposure } },
    vertexShader: 'void main() { gl_Position = vec4(position.xy, 0.0, 1.0); }',
    fragmentShader: /* glsl */ `
      uniform sampler2D uImage;
      uniform float uExposure;
      void main() {
        vec4 c = texelFetch(uImage, ivec2(gl_FragCoord.xy), 0);
        gl_FragColor = vec4(c.rgb * uExposure, c.a);
        #include <colorspace_fragment>
      }`,
    depthTest: false,
    depthWrite: false,
  }));
  output.frustumCulled = false;
  const outputScene = new THREE.Scene().add(output), outputCamera = new THREE.Camera();
  gltf.scene.updateMatrixWorld(true);
  const camera = frameBounds(new THREE.Box3().setFromObject(gltf.scene, true), p, p.width / p.height);
  const base = rotationYawPitchRoll(...p.rotate);

  function turn(degrees) {
    const L = rotateCoefficients(light.coefficients, light.lmax, multiply(rotationY(degrees), base));
    for (const { mesh, layout } of prt) {
      const uL = mesh.material.uniforms.uL.value;
      for (let ch = 0; ch < 3; ++ch)
        for (let j = 0; j < layout.k; ++j)
          // Bands the lighting lacks count as zero; bands the transfer lacks are not used.
          uL[ch * layout.k + j].set(...[0, 1, 2, 3].map((e) => (4 * j + e < Math.min(L.length, shCount(layout.lmax)) ? L[4 * j + e][ch] : 0)));
    }
    renderer.setRenderTarget(target);
    renderer.render(gltf.scene, camera);
    renderer.setRenderTarget(null);
    renderer.render(outputScene, outputCamera);
  }
  const summary = prt.map(({ layout }) => `PRT (${layout.mode}, lmax ${layout.lmax}, ${layout.channels === 3 ? 'RGB' : 'mono'})`);
  return { renderer, turn, summary: `${p.mesh}: ${summary.join(', ')}; ${lightFile}: lmax ${light.lmax}` };
}
