// Unit tests of the correspond page's DOM-free modules (formats, model,
// history, components), under node alone: node tests/web/correspond_unit_test.mjs

import assert from 'node:assert/strict';
import { test } from 'node:test';

import { triangleComponents } from '../../web/correspond/src/components.js';
import { parseLabels, parseMesh, parsePreview, readCorrespondences } from '../../web/correspond/src/formats.js';
import { History } from '../../web/correspond/src/history.js';
import * as model from '../../web/correspond/src/model.js';

// The server's little-endian layouts, written the plain way.
function meshBuffer(positions, indices) {
  const n = positions.length / 3;
  const m = indices.length / 3;
  const view = new DataView(new ArrayBuffer(12 + 12 * n + 12 * m));
  'SCNM'.split('').forEach((c, i) => view.setUint8(i, c.charCodeAt(0)));
  view.setUint32(4, n, true);
  view.setUint32(8, m, true);
  positions.forEach((p, i) => view.setFloat32(12 + 4 * i, p, true));
  indices.forEach((v, i) => view.setUint32(12 + 12 * n + 4 * i, v, true));
  return view.buffer;
}

function previewBuffer(poses, n) {
  const names = poses.map(({ name }) => new TextEncoder().encode(name));
  const size = 12 + names.reduce((sum, bytes) => sum + 4 + Math.ceil(bytes.length / 4) * 4 + 12 * n, 0);
  const view = new DataView(new ArrayBuffer(size));
  'SCNP'.split('').forEach((c, i) => view.setUint8(i, c.charCodeAt(0)));
  view.setUint32(4, poses.length, true);
  view.setUint32(8, n, true);
  let offset = 12;
  poses.forEach(({ positions }, p) => {
    view.setUint32(offset, names[p].length, true);
    names[p].forEach((byte, i) => view.setUint8(offset + 4 + i, byte));
    offset += 4 + Math.ceil(names[p].length / 4) * 4;
    positions.forEach((value, i) => view.setFloat32(offset + 4 * i, value, true));
    offset += 12 * n;
  });
  return view.buffer;
}

const square = { positions: [0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0], indices: [0, 1, 2, 0, 2, 3] };

test('parseMesh reads the SCNM layout and refuses broken ones', () => {
  const mesh = parseMesh(meshBuffer(square.positions, square.indices), 'scan');
  assert.equal(mesh.vertexCount, 4);
  assert.equal(mesh.triangleCount, 2);
  assert.deepEqual([...mesh.positions], square.positions);
  assert.deepEqual([...mesh.indices], square.indices);
  assert.throws(() => parseMesh(new ArrayBuffer(8), 'scan'), /scan: not a mesh answer/);
  assert.throws(
    () => parseMesh(meshBuffer(square.positions, square.indices).slice(0, 40), 'scan'),
    /need 84 bytes, got 40/,
  );
  assert.throws(() => parseMesh(meshBuffer(square.positions, [0, 1, 7]), 'scan'), /triangle 0 uses vertex 7 of 4/);
  assert.throws(() => parseMesh(meshBuffer(square.positions, []), 'template'), /template: no triangles/);
});

test('parsePreview reads names padded to 4 bytes, in UTF-8', () => {
  const poses = [
    { name: 'arms_up', positions: [1, 2, 3, 4, 5, 6] }, // 7 bytes: 1 byte of padding
    { name: 'knie_gebeugt_ä', positions: [7, 8, 9, 10, 11, 12] }, // 15 bytes
    { name: 'abcd', positions: [0, 0, 0, 0, 0, 0] }, // no padding
  ];
  const read = parsePreview(previewBuffer(poses, 2), 2);
  assert.deepEqual(
    read.map(({ name, positions }) => ({ name, positions: [...positions] })),
    poses,
  );
  assert.throws(() => parsePreview(previewBuffer(poses, 2), 3), /2 vertices, the scan has 3/);
  assert.throws(() => parsePreview(previewBuffer(poses, 2).slice(0, 60), 2), /truncated/);
});

test('parseLabels checks the labels against the template', () => {
  const labels = parseLabels({ version: 1, bones: ['pelvis', 'head'], triangle_bone: [1, 0] }, 2);
  assert.deepEqual([...labels.triangleBone], [1, 0]);
  assert.throws(() => parseLabels({ bones: ['pelvis'], triangle_bone: [0] }, 2), /1 labels for 2 template triangles/);
  assert.throws(() => parseLabels({ bones: ['pelvis'], triangle_bone: [0, 3] }, 2), /triangle 1 has label 3 of 1/);
});

test('readCorrespondences reads versions 1 and 2 and names what is wrong', () => {
  const v1 = readCorrespondences({ version: 1, pairs: [{ template: 3, target: 9 }] }, 'c.json');
  assert.deepEqual(v1, { pairs: [{ template: 3, target: 9, name: '' }], fixed: [] });
  const v2 = readCorrespondences(
    {
      version: 2,
      pairs: [{ template: 3, target: 9, name: 'knee' }],
      fixed_components: [{ triangle: 5, name: 'pedestal' }],
    },
    'c.json',
  );
  assert.deepEqual(v2.fixed, [{ triangle: 5, name: 'pedestal' }]);
  assert.throws(() => readCorrespondences([], 'c.json'), /c.json: not a JSON object/);
  assert.throws(() => readCorrespondences({ version: 3, pairs: [] }, 'c.json'), /"version" is 3/);
  assert.throws(() => readCorrespondences({ version: 2 }, 'c.json'), /no "pairs" array/);
  assert.throws(
    () => readCorrespondences({ version: 2, pairs: [{ template: -1, target: 2 }] }, 'c.json'),
    /pairs\[0\]: "template"/,
  );
  assert.throws(
    () => readCorrespondences({ version: 2, pairs: [], fixed_components: {} }, 'c.json'),
    /"fixed_components" is not an array/,
  );
});

test('components are numbered by their lowest vertex, unused vertices in none', () => {
  // Vertex 0 unused; triangles on {4,5,6} and on {1,2,3}, {2,3,7}.
  const components = triangleComponents(Uint32Array.from([4, 5, 6, 1, 2, 3, 7, 3, 2]), 8);
  assert.equal(components.count, 2);
  assert.deepEqual([...components.ofTriangle], [1, 0, 0]);
  assert.equal(components.ofVertex[0], -1);
});

test('model edits return new states; names count per segment', () => {
  const empty = model.emptyState;
  const one = model.addPair(empty, 10, 20, model.defaultPairName(empty, 'left_forearm'));
  assert.equal(one.pairs[0].name, 'left_forearm 1');
  const two = model.addPair(one, 11, 21, model.defaultPairName(one, 'left_forearm'));
  assert.equal(two.pairs[1].name, 'left_forearm 2');
  assert.equal(empty.pairs.length, 0);
  assert.notEqual(one.pairs[0].id, two.pairs[1].id);
  const renamed = model.renamePair(two, two.pairs[0].id, 'elbow');
  assert.equal(renamed.pairs[0].name, 'elbow');
  assert.equal(two.pairs[0].name, 'left_forearm 1');
  // After "left_forearm 1" was renamed, its name is free again.
  assert.equal(model.defaultPairName(renamed, 'left_forearm'), 'left_forearm 1');
  const deleted = model.deletePair(renamed, renamed.pairs[0].id);
  assert.deepEqual(model.toJson(deleted), {
    version: 2,
    pairs: [{ template: 11, target: 21, name: 'left_forearm 2' }],
    fixed_components: [],
  });
});

test('toggleFixed fixes a component once, by any of its triangles', () => {
  const componentOf = Int32Array.from([0, 0, 1, 1]);
  const fixed = model.toggleFixed(model.emptyState, 3, componentOf);
  assert.deepEqual(model.toJson(fixed).fixed_components, [{ triangle: 3, name: 'fixed 1' }]);
  const unfixed = model.toggleFixed(fixed, 2, componentOf); // another triangle of component 1
  assert.deepEqual(unfixed.fixed, []);
  const both = model.toggleFixed(fixed, 0, componentOf);
  assert.equal(both.fixed.length, 2);
});

test('stateFrom keeps file order as ids and marks unsure pairs', () => {
  const state = model.stateFrom(
    {
      pairs: [
        { template: 1, target: 2, name: 'a' },
        { template: 3, target: 4, name: 'b' },
      ],
      fixed: [],
    },
    [1],
  );
  assert.deepEqual(
    state.pairs.map((pair) => [pair.id, pair.unsure]),
    [
      [1, false],
      [2, true],
    ],
  );
  const added = model.addPair(state, 5, 6, 'c');
  assert.ok(added.pairs[2].id > 2, 'a new pair gets an unused id');
});

test('History undoes and redoes, and a new edit drops the redo list', () => {
  const seen = [];
  const history = new History('a');
  history.onChange((state) => seen.push(state));
  history.push('b', 'add');
  history.push('c', 'rename');
  assert.equal(history.undoLabel, 'rename');
  assert.ok(history.undo());
  assert.equal(history.state, 'b');
  assert.equal(history.redoLabel, 'rename');
  assert.ok(history.redo());
  assert.equal(history.state, 'c');
  history.undo();
  history.push('d', 'delete');
  assert.equal(history.canRedo, false);
  assert.ok(history.undo() && history.undo() && !history.undo());
  assert.equal(history.state, 'a');
  assert.deepEqual(seen, ['b', 'c', 'b', 'c', 'b', 'd', 'b', 'a']);
});
