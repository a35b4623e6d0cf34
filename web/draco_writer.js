// A Draco file (bitstream 2.2) of a triangle mesh or point cloud, positions only, without
// compression: the service's scans are Draco (docs/job_protocol.md), and three.js ships the
// Draco decoder but no encoder. The mesh uses the sequential method with uncompressed indices
// and the position attribute the generic (raw float32) sequential encoder, the simplest
// layout every Draco decoder reads; the server's own reader checks it like any upload.
//
//   const bytes = encodeDraco(positions /* Float32Array xyz... */, indices /* Uint32Array | null */);

class Bytes {
  constructor(capacity) {
    this.buf = new Uint8Array(capacity);
    this.view = new DataView(this.buf.buffer);
    this.at = 0;
  }
  u8(v) { this.buf[this.at++] = v; }
  u16(v) { this.view.setUint16(this.at, v, true); this.at += 2; }
  u32(v) { this.view.setUint32(this.at, v, true); this.at += 4; }
  f32(v) { this.view.setFloat32(this.at, v, true); this.at += 4; }
  // LEB128, as Draco's DecodeVarint reads it.
  varint(v) {
    do {
      let byte = v & 0x7f;
      v = Math.floor(v / 128);
      if (v > 0) byte |= 0x80;
      this.u8(byte);
    } while (v > 0);
  }
  ascii(s) { for (const c of s) this.u8(c.charCodeAt(0)); }
  done() { return this.buf.slice(0, this.at); }
}

const kTriangularMesh = 1, kPointCloud = 0;
const kSequentialEncoding = 0;
const kUncompressedIndices = 1;
const kPositionAttribute = 0, kFloat32 = 9, kGenericSequentialEncoder = 0;

export function encodeDraco(positions, indices) {
  const points = positions.length / 3;
  const faces = indices ? indices.length / 3 : 0;
  if (!Number.isInteger(points) || points === 0) throw new Error('no vertices to encode');
  const out = new Bytes(64 + positions.length * 4 + faces * 12 + 16);
  out.ascii('DRACO');
  out.u8(2);  // bitstream 2.2
  out.u8(2);
  out.u8(indices ? kTriangularMesh : kPointCloud);
  out.u8(kSequentialEncoding);
  out.u16(0);  // flags: no metadata
  if (indices) {
    out.varint(faces);
    out.varint(points);
    out.u8(kUncompressedIndices);
    // The index width the decoder expects for this many points.
    const put = points < 256 ? (i) => out.u8(i)
              : points < (1 << 16) ? (i) => out.u16(i)
              : points < (1 << 21) ? (i) => out.varint(i)
                                   : (i) => out.u32(i);
    for (let i = 0; i < indices.length; ++i) {
      if (indices[i] >= points) throw new Error(`face index ${indices[i]} past ${points} vertices`);
      put(indices[i]);
    }
  } else {
    out.u32(points);  // a point cloud's sequential header: the point count
  }
  out.u8(1);           // attribute decoders
  out.varint(1);       // attributes in it
  out.u8(kPositionAttribute);
  out.u8(kFloat32);
  out.u8(3);           // components
  out.u8(0);           // not normalised
  out.varint(0);       // unique id
  out.u8(kGenericSequentialEncoder);
  for (let i = 0; i < positions.length; ++i) out.f32(positions[i]);
  return out.done();
}
