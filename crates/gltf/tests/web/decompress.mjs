// Rewrites a .glb compressed with EXT_meshopt_compression (gltfpack -c/-cc)
// as a plain one, decoding every compressed bufferView with meshoptimizer's
// own decoder (as shipped with three.js): node decompress.mjs in.glb out.glb
import { readFileSync, writeFileSync } from 'node:fs';
import { MeshoptDecoder } from 'three/examples/jsm/libs/meshopt_decoder.module.js';

const [input, output] = process.argv.slice(2);
const glb = readFileSync(input);
if (glb.readUInt32LE(0) !== 0x46546c67) throw new Error(`${input}: not a GLB`);
const jsonLength = glb.readUInt32LE(12);
const json = JSON.parse(glb.subarray(20, 20 + jsonLength).toString('utf8'));
const binStart = 20 + jsonLength + 8;
const bin = glb.subarray(binStart, binStart + glb.readUInt32LE(20 + jsonLength));
await MeshoptDecoder.ready;

const NAMES = ['EXT_meshopt_compression', 'KHR_meshopt_compression'];
const parts = [];
let offset = 0;
for (const view of json.bufferViews ?? []) {
  const ext = NAMES.map((n) => view.extensions?.[n]).find((e) => e);
  let bytes;
  if (ext) {
    if ((ext.buffer ?? 0) !== 0) throw new Error('compressed data outside the GLB buffer');
    const source = new Uint8Array(bin.buffer, bin.byteOffset + (ext.byteOffset ?? 0), ext.byteLength);
    bytes = new Uint8Array(ext.count * ext.byteStride);
    MeshoptDecoder.decodeGltfBuffer(bytes, ext.count, ext.byteStride, source, ext.mode, ext.filter ?? 'NONE');
    delete view.extensions;
  } else {
    if ((view.buffer ?? 0) !== 0) throw new Error('data outside the GLB buffer');
    bytes = new Uint8Array(bin.buffer, bin.byteOffset + (view.byteOffset ?? 0), view.byteLength);
  }
  const pad = (4 - (offset % 4)) % 4;
  if (pad) parts.push(new Uint8Array(pad));
  offset += pad;
  view.buffer = 0;
  view.byteOffset = offset;
  view.byteLength = bytes.length;
  parts.push(bytes);
  offset += bytes.length;
}
const strip = (list) => (list ?? []).filter((e) => !NAMES.includes(e));
json.extensionsUsed = strip(json.extensionsUsed);
json.extensionsRequired = strip(json.extensionsRequired);
if (!json.extensionsRequired.length) delete json.extensionsRequired;
json.buffers = [{ byteLength: offset }];

const body = Buffer.concat(parts.map((p) => Buffer.from(p.buffer, p.byteOffset, p.byteLength)));
const binPadded = Buffer.concat([body, Buffer.alloc((4 - (body.length % 4)) % 4)]);
let text = Buffer.from(JSON.stringify(json), 'utf8');
text = Buffer.concat([text, Buffer.alloc((4 - (text.length % 4)) % 4, 0x20)]);
const header = Buffer.alloc(12);
header.writeUInt32LE(0x46546c67, 0);
header.writeUInt32LE(2, 4);
header.writeUInt32LE(12 + 8 + text.length + 8 + binPadded.length, 8);
const chunk = (len, type) => { const b = Buffer.alloc(8); b.writeUInt32LE(len, 0); b.writeUInt32LE(type, 4); return b; };
writeFileSync(output, Buffer.concat([header, chunk(text.length, 0x4e4f534a), text, chunk(binPadded.length, 0x004e4942), binPadded]));
