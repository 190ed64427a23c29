// Connected components of a triangle mesh, numbered as the server's
// CheckMesh numbers them: in the order of their lowest vertex index, vertices
// in no triangle belonging to none. The server's messages ("component 3 has
// no marker") then name the same components as the page.

// indices  Uint32Array(3m) triangle vertex indices
// Returns {count, ofTriangle: Int32Array(m), ofVertex: Int32Array(n), -1 for
// a vertex in no triangle}.
export function triangleComponents(indices, vertexCount) {
  const parent = new Int32Array(vertexCount);
  for (let v = 0; v < vertexCount; ++v) parent[v] = v;
  const find = (v) => {
    while (parent[v] !== v) {
      parent[v] = parent[parent[v]]; // path halving
      v = parent[v];
    }
    return v;
  };
  const union = (a, b) => {
    a = find(a);
    b = find(b);
    // The smaller index becomes the root, so a root is its component's lowest vertex.
    if (a < b) parent[b] = a;
    else if (b < a) parent[a] = b;
  };
  const used = new Uint8Array(vertexCount);
  for (let i = 0; i < indices.length; i += 3) {
    union(indices[i], indices[i + 1]);
    union(indices[i], indices[i + 2]);
    used[indices[i]] = used[indices[i + 1]] = used[indices[i + 2]] = 1;
  }
  const ofVertex = new Int32Array(vertexCount).fill(-1);
  let count = 0;
  for (let v = 0; v < vertexCount; ++v) {
    if (!used[v]) continue;
    const root = find(v);
    // Roots are the lowest vertex of their component, so they are met first.
    ofVertex[v] = root === v ? count++ : ofVertex[root];
  }
  const ofTriangle = new Int32Array(indices.length / 3);
  for (let t = 0; t < ofTriangle.length; ++t) ofTriangle[t] = ofVertex[indices[3 * t]];
  return { count, ofTriangle, ofVertex };
}
