// The binary formats of the server's API and the correspondences JSON, read
// into plain typed arrays and objects. Nothing here touches the DOM or
// three.js, so tests/web can run it under node.
//
// Binary layouts (little-endian):
//   mesh    "SCNM", uint32 n, uint32 m, float32[3n] positions, uint32[3m] indices
//   preview "SCNP", uint32 P, uint32 n, then P times: uint32 L, L bytes UTF-8
//           name, zero padding to a multiple of 4, float32[3n] positions

function magic(view, offset) {
  return String.fromCharCode(...[0, 1, 2, 3].map((i) => view.getUint8(offset + i)));
}

// Copies `count` little-endian float32 values at byte `offset` (a typed array
// view would need an aligned offset and a little-endian machine).
function readFloats(view, offset, count) {
  const out = new Float32Array(count);
  for (let i = 0; i < count; ++i) out[i] = view.getFloat32(offset + 4 * i, true);
  return out;
}

function readUints(view, offset, count) {
  const out = new Uint32Array(count);
  for (let i = 0; i < count; ++i) out[i] = view.getUint32(offset + 4 * i, true);
  return out;
}

// Reads a mesh answer of GET /api/mesh/*. `what` names it in errors.
// Returns {vertexCount, triangleCount, positions: Float32Array(3n),
// indices: Uint32Array(3m)}; throws an Error saying what is wrong.
export function parseMesh(buffer, what) {
  const view = new DataView(buffer);
  if (buffer.byteLength < 12 || magic(view, 0) !== 'SCNM') {
    throw new Error(`${what}: not a mesh answer (no "SCNM" header, ${buffer.byteLength} bytes)`);
  }
  const n = view.getUint32(4, true);
  const m = view.getUint32(8, true);
  const expected = 12 + 12 * n + 12 * m;
  if (buffer.byteLength !== expected) {
    throw new Error(`${what}: ${n} vertices and ${m} triangles need ${expected} bytes, got ${buffer.byteLength}`);
  }
  if (m === 0) throw new Error(`${what}: no triangles`);
  const positions = readFloats(view, 12, 3 * n);
  const indices = readUints(view, 12 + 12 * n, 3 * m);
  for (let i = 0; i < indices.length; ++i) {
    if (indices[i] >= n) {
      throw new Error(`${what}: triangle ${Math.floor(i / 3)} uses vertex ${indices[i]} of ${n}`);
    }
  }
  for (let i = 0; i < positions.length; ++i) {
    if (!Number.isFinite(positions[i])) {
      throw new Error(`${what}: vertex ${Math.floor(i / 3)} is not finite`);
    }
  }
  return { vertexCount: n, triangleCount: m, positions, indices };
}

// Reads an answer of POST /api/preview for a scan of `vertexCount` vertices.
// Returns [{name, positions: Float32Array(3n)}].
export function parsePreview(buffer, vertexCount) {
  const view = new DataView(buffer);
  if (buffer.byteLength < 12 || magic(view, 0) !== 'SCNP') {
    throw new Error(`preview: not a preview answer (no "SCNP" header, ${buffer.byteLength} bytes)`);
  }
  const poseCount = view.getUint32(4, true);
  const n = view.getUint32(8, true);
  if (n !== vertexCount) {
    throw new Error(`preview: ${n} vertices, the scan has ${vertexCount}`);
  }
  const decoder = new TextDecoder();
  const poses = [];
  let offset = 12;
  for (let p = 0; p < poseCount; ++p) {
    if (offset + 4 > buffer.byteLength) throw new Error(`preview: truncated at pose ${p}`);
    const length = view.getUint32(offset, true);
    offset += 4;
    if (offset + length + 12 * n > buffer.byteLength) throw new Error(`preview: truncated at pose ${p}`);
    const name = decoder.decode(new Uint8Array(buffer, offset, length));
    offset += length + ((4 - (length % 4)) % 4);
    if (offset + 12 * n > buffer.byteLength) throw new Error(`preview: truncated at pose ${p} ("${name}")`);
    poses.push({ name, positions: readFloats(view, offset, 3 * n) });
    offset += 12 * n;
  }
  if (offset !== buffer.byteLength) {
    throw new Error(`preview: ${buffer.byteLength - offset} bytes after the last pose`);
  }
  return poses;
}

// Checks a GET /api/template/labels answer against the template's triangle
// count. Returns {bones: [names], triangleBone: Int32Array(m)}.
export function parseLabels(json, triangleCount) {
  if (!json || !Array.isArray(json.bones) || !Array.isArray(json.triangle_bone)) {
    throw new Error('template labels: no "bones" and "triangle_bone" lists');
  }
  if (json.triangle_bone.length !== triangleCount) {
    throw new Error(`template labels: ${json.triangle_bone.length} labels for ${triangleCount} template triangles`);
  }
  const triangleBone = Int32Array.from(json.triangle_bone);
  for (let t = 0; t < triangleBone.length; ++t) {
    if (!(triangleBone[t] >= 0 && triangleBone[t] < json.bones.length)) {
      throw new Error(`template labels: triangle ${t} has label ${json.triangle_bone[t]} of ${json.bones.length}`);
    }
  }
  return { bones: json.bones.map(String), triangleBone };
}

function isIndex(value) {
  return Number.isInteger(value) && value >= 0;
}

// Reads a correspondences JSON (version 1 or 2) into
// {pairs: [{template, target, name}], fixed: [{triangle, name}]}. Only the
// shape is checked here (what the page needs to show it); the server's
// /api/check judges the rest. `source` names the file in errors.
export function readCorrespondences(json, source) {
  const fail = (what) => {
    throw new Error(`${source}: ${what}`);
  };
  if (json === null || typeof json !== 'object' || Array.isArray(json)) fail('not a JSON object');
  if (json.version !== 1 && json.version !== 2) fail(`"version" is ${JSON.stringify(json.version)}, not 1 or 2`);
  if (!Array.isArray(json.pairs)) fail('no "pairs" array');
  const pairs = json.pairs.map((pair, k) => {
    if (pair === null || typeof pair !== 'object') fail(`pairs[${k}] is not an object`);
    if (!isIndex(pair.template)) fail(`pairs[${k}]: "template" is not a triangle index`);
    if (!isIndex(pair.target)) fail(`pairs[${k}]: "target" is not a triangle index`);
    return { template: pair.template, target: pair.target, name: typeof pair.name === 'string' ? pair.name : '' };
  });
  const fixedJson = json.fixed_components ?? [];
  if (!Array.isArray(fixedJson)) fail('"fixed_components" is not an array');
  const fixed = fixedJson.map((entry, k) => {
    if (entry === null || typeof entry !== 'object') fail(`fixed_components[${k}] is not an object`);
    if (!isIndex(entry.triangle)) fail(`fixed_components[${k}]: "triangle" is not a triangle index`);
    return { triangle: entry.triangle, name: typeof entry.name === 'string' ? entry.name : '' };
  });
  return { pairs, fixed };
}
