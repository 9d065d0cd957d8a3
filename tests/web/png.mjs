// A PNG reader for the web client's test: 8-bit greyscale, RGB or RGBA
// (with or without alpha), non-interlaced, which is what Chromium's
// screenshots and shbake's PNG output are. Returns { width, height, rgb }
// with rgb a Uint8Array of width*height*3 (alpha dropped: both images are
// opaque). Inflates with node's zlib; anything else is an error.
import { inflateSync } from 'node:zlib';

export function readPng(bytes, name) {
  const fail = (why) => { throw new Error(`${name}: ${why}`); };
  const signature = [137, 80, 78, 71, 13, 10, 26, 10];
  if (bytes.length < 8 || signature.some((b, i) => bytes[i] !== b)) fail('not a PNG');
  let pos = 8, width = 0, height = 0, colour = -1, idat = [];
  while (pos + 8 <= bytes.length) {
    const len = bytes.readUInt32BE(pos), type = bytes.toString('latin1', pos + 4, pos + 8);
    const data = bytes.subarray(pos + 8, pos + 8 + len);
    if (type === 'IHDR') {
      width = data.readUInt32BE(0), height = data.readUInt32BE(4);
      const [depth, c, , , interlace] = data.subarray(8, 13);
      if (depth !== 8 || interlace !== 0 || ![0, 2, 4, 6].includes(c)) fail(`PNG depth ${depth}, colour type ${c}, interlace ${interlace} is not read here`);
      colour = c;
    } else if (type === 'IDAT') idat.push(data);
    else if (type === 'IEND') break;
    pos += 12 + len;
  }
  if (colour < 0) fail('no IHDR');
  const channels = { 0: 1, 2: 3, 4: 2, 6: 4 }[colour], stride = width * channels;
  const raw = inflateSync(Buffer.concat(idat));
  if (raw.length !== height * (stride + 1)) fail('truncated image data');
  const px = new Uint8Array(height * stride);
  for (let y = 0; y < height; ++y) {
    const filter = raw[y * (stride + 1)], line = raw.subarray(y * (stride + 1) + 1, (y + 1) * (stride + 1));
    for (let x = 0; x < stride; ++x) {
      const a = x >= channels ? px[y * stride + x - channels] : 0, b = y > 0 ? px[(y - 1) * stride + x] : 0;
      const c = x >= channels && y > 0 ? px[(y - 1) * stride + x - channels] : 0;
      let p;
      switch (filter) {
        case 0: p = 0; break;
        case 1: p = a; break;
        case 2: p = b; break;
        case 3: p = (a + b) >> 1; break;
        case 4: {
          const q = a + b - c, pa = Math.abs(q - a), pb = Math.abs(q - b), pc = Math.abs(q - c);
          p = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
          break;
        }
        default: fail(`PNG filter ${filter}`);
      }
      px[y * stride + x] = (line[x] + p) & 255;
    }
  }
  const rgb = new Uint8Array(width * height * 3);
  for (let i = 0; i < width * height; ++i)
    for (let k = 0; k < 3; ++k) rgb[3 * i + k] = px[i * channels + (channels < 3 ? 0 : k)];
  return { width, height, rgb };
}
