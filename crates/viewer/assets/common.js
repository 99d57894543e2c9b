// Decoding of the embedded data: base64 -> zlib (the browser's own
// DecompressionStream) -> little-endian 16-bit values -> positions in cm.
(function (root) {
  "use strict";

  function b64ToBytes(s) {
    var bin = atob(s);
    var out = new Uint8Array(bin.length);
    for (var i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
    return out;
  }

  function inflate(bytes) {
    var stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("deflate"));
    return new Response(stream).arrayBuffer().then(function (buf) {
      return new Uint8Array(buf);
    });
  }

  function unpack(b64) {
    return inflate(b64ToBytes(b64));
  }

  function int16s(bytes) {
    var n = bytes.length >> 1;
    var out = new Int16Array(n);
    var dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    for (var i = 0; i < n; i++) out[i] = dv.getInt16(2 * i, true);
    return out;
  }

  function uint16s(bytes) {
    var n = bytes.length >> 1;
    var out = new Uint16Array(n);
    var dv = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
    for (var i = 0; i < n; i++) out[i] = dv.getUint16(2 * i, true);
    return out;
  }

  // Undoes the frame deltas (wrapping 16-bit sums).
  function undelta(d, perFrame) {
    var q = new Int16Array(d.length);
    for (var i = 0; i < d.length; i++) {
      var prev = i >= perFrame ? q[i - perFrame] : 0;
      q[i] = (prev + d[i]) << 16 >> 16;
    }
    return q;
  }

  function addTo(d, ref) {
    var q = new Int16Array(d.length);
    for (var i = 0; i < d.length; i++) q[i] = ((ref[i] || 0) + d[i]) << 16 >> 16;
    return q;
  }

  function dequantize(q, box) {
    var out = new Float32Array(q.length);
    for (var i = 0; i < q.length; i++) {
      var a = i % 3;
      out[i] = box.min[a] + (q[i] + 32768) * box.scale[a];
    }
    return out;
  }

  // Quantized positions of a frame-delta packed clip.
  function unpackPositions(b64, points) {
    return unpack(b64).then(function (bytes) {
      return undelta(int16s(bytes), points * 3);
    });
  }

  function unpackDifference(b64, ref) {
    return unpack(b64).then(function (bytes) {
      return addTo(int16s(bytes), ref);
    });
  }

  function unpackU16(b64) {
    return unpack(b64).then(uint16s);
  }

  function readData() {
    var el = document.getElementById("mocap-data");
    return JSON.parse(el.textContent);
  }

  var api = {
    b64ToBytes: b64ToBytes,
    inflate: inflate,
    unpackPositions: unpackPositions,
    unpackDifference: unpackDifference,
    unpackU16: unpackU16,
    dequantize: dequantize,
    readData: readData,
  };
  if (typeof module !== "undefined" && module.exports) module.exports = api;
  else root.MocapCommon = api;
})(typeof window !== "undefined" ? window : this);
