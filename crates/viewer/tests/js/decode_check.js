// Decodes packed arrays written by tests/js.rs with assets/common.js and
// prints them. Usage: node decode_check.js ASSET_DIR PACKED.json
"use strict";
const fs = require("fs");
const path = require("path");
const C = require(path.join(process.argv[2], "common.js"));
const p = JSON.parse(fs.readFileSync(process.argv[3], "utf8"));
(async () => {
  const q = await C.unpackPositions(p.positions, p.points);
  const d = await C.unpackDifference(p.difference, q);
  const u = await C.unpackU16(p.u16);
  const cm = C.dequantize(q, p.box);
  process.stdout.write(JSON.stringify({ q: Array.from(q), d: Array.from(d), u: Array.from(u), cm: Array.from(cm) }));
})().catch((e) => {
  console.error(e);
  process.exit(1);
});
