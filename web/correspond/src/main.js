// The page of `scanimate correspond`: loads the session, shows the template
// and the scan, and edits the correspondences between them (README.md).

import { api, request } from './api.js';
import {
  FIXED_COLOR,
  FOCUS_COLOR,
  FOCUS_COMPONENT_COLOR,
  PENDING_COLOR,
  SCAN_COLOR,
  hexToCss,
  markerColor,
  segmentColor,
} from './colors.js';
import { triangleComponents } from './components.js';
import { parseLabels, parseMesh, parsePreview, readCorrespondences } from './formats.js';
import { History } from './history.js';
import * as model from './model.js';
import { markIssues, renderChecks, renderFixed, renderMarkers, renderNotes, selectRow } from './panel.js';
import { MeshView } from './view.js';

const CHECK_DELAY_MS = 300;
const PREVIEW_DELAY_MS = 1000;

const byTestId = (id) => document.querySelector(`[data-testid="${id}"]`);

// The error banner: one line per source ("save", "check", "preview"...), so
// that a later success of the same request clears its own line only.
class Banner {
  constructor(element) {
    this.element = element;
    this.list = element.querySelector('ul');
    this.lines = new Map();
    element.querySelector('button').addEventListener('click', () => {
      this.lines.clear();
      this.update();
    });
  }

  show(source, message) {
    this.lines.set(source, message);
    this.update();
  }

  clear(source) {
    if (this.lines.delete(source)) this.update();
  }

  messages() {
    return [...this.lines.values()];
  }

  update() {
    this.element.hidden = this.lines.size === 0;
    this.list.replaceChildren(
      ...[...this.lines.values()].map((message) => {
        const item = document.createElement('li');
        item.dataset.testid = 'error-message';
        item.textContent = message;
        return item;
      }),
    );
  }
}

class CorrespondApp {
  constructor() {
    this.banner = new Banner(byTestId('error-banner'));
    this.history = new History(model.emptyState);
    this.savedState = model.emptyState;
    this.selectedId = null;
    this.pending = { template: null, target: null };
    this.check = { answer: null, state: null, seq: 0, timer: 0, running: false };
    this.preview = { poses: [], seq: 0, timer: 0 };
    this.views = {};
    this.ready = new Promise((resolve, reject) => {
      this.resolveReady = resolve;
      this.rejectReady = reject;
    });
    this.ready.catch(() => {}); // a failed load is shown in the banner; the hook's caller sees the rejection
  }

  status(message) {
    byTestId('status').textContent = message;
  }

  // Loads everything, then shows it. Each failing request is named in the
  // banner with the server's message; the meshes are needed, the rest is not.
  async start() {
    this.installHook();
    this.status('Loading the session and the meshes…');
    const [session, templateMesh, scanMesh, labels, file] = await Promise.allSettled([
      api.session(),
      api.mesh('template').then((buffer) => parseMesh(buffer, 'template mesh')),
      api.mesh('scan').then((buffer) => parseMesh(buffer, 'scan mesh')),
      api.labels(),
      api.correspondences(),
    ]);
    const failures = [
      ['session', 'Session', session],
      ['template', 'Template mesh', templateMesh],
      ['scan', 'Scan mesh', scanMesh],
      ['labels', 'Template labels', labels],
      ['file', 'Correspondences file', file],
    ].filter(([, , result]) => result.status === 'rejected');
    for (const [source, what, result] of failures) this.banner.show(source, `${what}: ${result.reason.message}`);

    this.session = session.status === 'fulfilled' ? session.value : null;
    if (templateMesh.status === 'rejected' || scanMesh.status === 'rejected') {
      this.status('The meshes could not be loaded: see the message above.');
      this.rejectReady(new Error(this.banner.messages().join('; ')));
      return;
    }
    try {
      this.setUpTemplate(templateMesh.value, labels.status === 'fulfilled' ? labels.value : null);
      this.setUpScan(scanMesh.value);
    } catch (error) {
      // WebGL missing, labels of another template...
      this.banner.show('setup', error.message);
      this.status('The page could not show the meshes: see the message above.');
      this.rejectReady(error);
      return;
    }
    this.showSessionInfo();
    this.wireControls();
    let initial = model.emptyState;
    if (file.status === 'fulfilled') {
      try {
        initial = model.stateFrom(readCorrespondences(file.value, this.fileName()));
      } catch (error) {
        this.banner.show('file', error.message);
      }
    }
    // The file as loaded is the bottom of the undo history, not an edit.
    this.savedState = initial;
    this.history = new History(initial);
    this.history.onChange(() => this.stateChanged());
    this.stateChanged();
    // Resolve once a frame with both meshes has been drawn.
    await new Promise((resolve) => requestAnimationFrame(() => requestAnimationFrame(resolve)));
    this.status(
      'Click a template triangle and a scan triangle to pair them; shift-click a scan triangle to fix its component.',
    );
    this.resolveReady();
  }

  fileName() {
    return this.session?.correspondences_file || 'correspondences file';
  }

  // ---- meshes ----

  setUpTemplate(mesh, labelsJson) {
    this.template = mesh;
    this.segments = this.session?.template?.segments ?? [];
    this.triangleBone = null;
    if (labelsJson) {
      try {
        const labels = parseLabels(labelsJson, mesh.triangleCount);
        this.segments = labels.bones;
        this.triangleBone = labels.triangleBone;
      } catch (error) {
        this.banner.show('labels', error.message);
      }
    }
    const colors = new Float32Array(3 * mesh.triangleCount);
    const palette = this.segments.map((_, label) => segmentColor(label));
    for (let t = 0; t < mesh.triangleCount; ++t) {
      colors.set(this.triangleBone ? palette[this.triangleBone[t]] : SCAN_COLOR, 3 * t);
    }
    this.views.template = new MeshView(byTestId('template-view'), {
      onPick: (hit, event) => this.picked('template', hit, event),
    });
    this.views.template.setMesh(mesh.positions, mesh.indices, { triangleColors: colors });
  }

  setUpScan(mesh) {
    this.scan = mesh;
    this.components = triangleComponents(mesh.indices, mesh.vertexCount);
    this.views.scan = new MeshView(byTestId('scan-view'), { onPick: (hit, event) => this.picked('scan', hit, event) });
    this.focusComponent = -1; // a component a warning points at, or -1
    this.views.scan.setMesh(mesh.positions, mesh.indices, { vertexColors: this.scanColors([]) });
    this.scanColorsShown = { fixed: [], focus: -1 };
    this.views.preview = new MeshView(byTestId('preview-view'));
    this.views.preview.setMesh(mesh.positions, mesh.indices, { vertexColors: this.scanColors([]) });
    this.views.preview.setMeshVisible(false); // until a preview comes
  }

  // Per-vertex colours of the scan: neutral, fixed components and the
  // focused one apart.
  scanColors(fixed) {
    const colors = new Float32Array(3 * this.scan.vertexCount);
    const fixedComponents = new Set(fixed.map((entry) => this.componentOf(entry.triangle)));
    const ofVertex = this.components.ofVertex;
    for (let v = 0; v < this.scan.vertexCount; ++v) {
      const component = ofVertex[v];
      const color =
        component === this.focusComponent
          ? FOCUS_COMPONENT_COLOR
          : fixedComponents.has(component)
            ? FIXED_COLOR
            : SCAN_COLOR;
      colors.set(color, 3 * v);
    }
    return colors;
  }

  // Recolours the scan when the fixed components or the focus changed.
  updateScanColors() {
    const fixed = this.state.fixed;
    if (this.scanColorsShown.fixed === fixed && this.scanColorsShown.focus === this.focusComponent) return;
    const colors = this.scanColors(fixed);
    this.views.scan.setVertexColors(colors);
    this.views.preview.setVertexColors(colors);
    this.scanColorsShown = { fixed, focus: this.focusComponent };
  }

  segmentOfTemplate(t) {
    return this.triangleBone && t < this.triangleBone.length ? this.triangleBone[t] : -1;
  }

  segmentName(t) {
    const label = this.segmentOfTemplate(t);
    return label >= 0 ? this.segments[label] : 'template';
  }

  componentOf(triangle) {
    return triangle < this.scan.triangleCount ? this.components.ofTriangle[triangle] : -1;
  }

  showSessionInfo() {
    const s = this.session;
    const template = s?.template?.file ?? 'template';
    const scan = s?.scan?.file ?? 'scan';
    byTestId('files').textContent = `${template} ↔ ${scan} · ${this.fileName()}`;
    byTestId('template-info').textContent =
      `${this.template.triangleCount} triangles, ${this.segments.length} segments`;
    byTestId('scan-info').textContent =
      `${this.scan.triangleCount} triangles, ${this.components.count} component${this.components.count === 1 ? '' : 's'}`;
  }

  // ---- editing ----

  get state() {
    return this.history.state;
  }

  commit(state, label) {
    this.history.push(state, label);
  }

  // A click in a view. hit: {triangle}, {marker: index} or null.
  picked(side, hit, event) {
    if (hit === null) {
      this.select(null);
      return;
    }
    const key = side === 'template' ? 'template' : 'target';
    if (hit.marker !== undefined) {
      const triangle = this.views[side].markerTriangles[hit.marker];
      const pair = model.pairUsing(this.state, key, triangle);
      if (pair) this.select(pair.id, { scroll: true });
      return;
    }
    const triangle = hit.triangle;
    if (event.shiftKey) {
      if (side === 'scan') {
        const component = this.componentOf(triangle);
        const wasFixed = this.state.fixed.some((entry) => this.componentOf(entry.triangle) === component);
        this.commit(
          model.toggleFixed(this.state, triangle, this.components.ofTriangle),
          wasFixed ? 'unfix component' : 'fix component',
        );
        this.status(`Component ${component} ${wasFixed ? 'moves with its markers again' : 'is kept at rest'}.`);
      } else {
        this.status('Shift-click fixes a scan component; the template has none to fix.');
      }
      return;
    }
    const used = model.pairUsing(this.state, key, triangle);
    if (used) {
      this.select(used.id, { scroll: true });
      this.status(`That ${side} triangle is already marked (${used.name || 'unnamed'}).`);
      return;
    }
    this.pending[key] = triangle;
    if (this.pending.template !== null && this.pending.target !== null) {
      const name = model.defaultPairName(this.state, this.segmentName(this.pending.template));
      const next = model.addPair(this.state, this.pending.template, this.pending.target, name);
      this.pending = { template: null, target: null };
      this.selectedId = next.pairs[next.pairs.length - 1].id;
      this.commit(next, 'add marker');
      this.status(`Added "${name}".`);
    } else {
      const other = side === 'template' ? 'scan' : 'template';
      const where =
        side === 'template' ? ` (${this.segmentName(triangle)})` : ` (component ${this.componentOf(triangle)})`;
      this.status(`${side} triangle ${triangle}${where} chosen: click its ${other} triangle (Esc cancels).`);
      this.refreshMarkers();
    }
  }

  select(id, { scroll = false } = {}) {
    this.selectedId = id;
    selectRow(byTestId('markers'), id, { scroll });
    this.refreshMarkers();
  }

  clearPending() {
    this.pending = { template: null, target: null };
    this.refreshMarkers();
  }

  deletePair(id) {
    if (this.selectedId === id) this.selectedId = null;
    this.commit(model.deletePair(this.state, id), 'delete marker');
  }

  // Replaces the whole set (load, open, suggestion) as one undoable edit.
  replaceAll(state, label) {
    this.selectedId = null;
    this.pending = { template: null, target: null };
    this.commit(state, label);
  }

  // ---- showing the state ----

  stateChanged() {
    const state = this.state;
    if (!state.pairs.some((pair) => pair.id === this.selectedId)) this.selectedId = null;
    this.updateScanColors();
    this.refreshMarkers();
    renderMarkers(byTestId('markers'), state, {
      segments: this.segments,
      segmentOfTemplate: (t) => this.segmentOfTemplate(t),
      unknownTitle: this.triangleBone ? 'template triangle out of range' : 'no segment labels',
      selectedId: this.selectedId,
      handlers: {
        select: (id) => this.select(id),
        rename: (id, name) => this.commit(model.renamePair(this.state, id, name.trim()), 'rename'),
        remove: (id) => this.deletePair(id),
      },
    });
    byTestId('marker-count').textContent = String(state.pairs.length);
    renderFixed(byTestId('fixed'), state.fixed, {
      componentOf: (t) => this.componentOf(t),
      handlers: {
        remove: (id) => this.commit(model.deleteFixed(this.state, id), 'unfix component'),
        focus: (t) => this.focusScanTriangle(t),
      },
    });
    this.markIssues();
    this.updateButtons();
    this.scheduleCheck();
    if (byTestId('preview-auto').checked) this.schedulePreview();
  }

  refreshMarkers() {
    const state = this.state;
    const make = (side, key, mesh) => {
      const markers = [];
      for (const pair of state.pairs) {
        if (pair[key] >= mesh.triangleCount) continue; // out of range: the checks say so
        markers.push({ triangle: pair[key], color: markerColor(pair.id), selected: pair.id === this.selectedId });
      }
      if (this.pending[key] !== null)
        markers.push({ triangle: this.pending[key], color: PENDING_COLOR, selected: false, large: true });
      this.views[side].setMarkers(markers);
      this.views[side].setOverlay('pending', this.pending[key], PENDING_COLOR);
    };
    make('template', 'template', this.template);
    make('scan', 'target', this.scan);
    byTestId('template-pending').textContent =
      this.pending.template !== null
        ? `chosen: ${this.segmentName(this.pending.template)} triangle ${this.pending.template}`
        : '';
    byTestId('scan-pending').textContent =
      this.pending.target !== null ? `chosen: triangle ${this.pending.target}` : '';
  }

  // Shows scan triangle `triangle` and its component in orange (null: none).
  focusScanTriangle(triangle) {
    const valid = triangle !== null && triangle >= 0 && triangle < this.scan.triangleCount;
    this.views.scan.setOverlay('focus', valid ? triangle : null, FOCUS_COLOR);
    this.focusComponent = valid ? this.componentOf(triangle) : -1;
    this.updateScanColors();
    if (valid)
      this.status(
        `Scan triangle ${triangle} and its component ${this.focusComponent} are shown in orange (Esc clears).`,
      );
  }

  updateButtons() {
    const undo = byTestId('undo');
    const redo = byTestId('redo');
    undo.disabled = !this.history.canUndo;
    redo.disabled = !this.history.canRedo;
    undo.title = this.history.canUndo ? `Undo ${this.history.undoLabel} (Ctrl+Z)` : 'Nothing to undo';
    redo.title = this.history.canRedo ? `Redo ${this.history.redoLabel} (Ctrl+Shift+Z, Ctrl+Y)` : 'Nothing to redo';
    byTestId('dirty').hidden = this.state === this.savedState;
  }

  // ---- checks ----

  scheduleCheck() {
    clearTimeout(this.check.timer);
    this.check.timer = setTimeout(() => this.runCheck(), CHECK_DELAY_MS);
    this.renderChecks(true);
  }

  async runCheck() {
    const state = this.state;
    const seq = ++this.check.seq;
    this.check.running = true;
    try {
      const answer = await api.check(model.toJson(state));
      if (seq !== this.check.seq) return; // a later check is on its way
      this.showCheck(answer, state);
      this.banner.clear('check');
    } catch (error) {
      if (seq !== this.check.seq) return;
      this.banner.show('check', `Check: ${error.message}`);
    } finally {
      if (seq === this.check.seq) {
        this.check.running = false;
        this.renderChecks(false);
      }
    }
  }

  // answer: a check object (also part of the save answer) about `state`.
  showCheck(answer, state) {
    this.check.answer = { errors: answer.errors ?? [], warnings: answer.warnings ?? [], ok: answer.ok };
    this.check.state = state;
    this.renderChecks(false);
    this.markIssues();
  }

  renderChecks(pending) {
    renderChecks(byTestId('warnings'), byTestId('check-status'), this.check.answer, {
      pending: pending || this.check.running,
      handlers: { warning: (warning) => this.warningClicked(warning) },
    });
  }

  // The pair index of a warning is an index into the pairs it was about.
  pairOfWarning(warning) {
    if (warning.pair === null || warning.pair === undefined || !this.check.state) return null;
    return this.check.state.pairs[warning.pair] ?? null;
  }

  warningClicked(warning) {
    const pair = this.pairOfWarning(warning);
    if (pair && this.state.pairs.includes(pair)) {
      this.select(pair.id, { scroll: true });
      this.status(`Selected "${pair.name || 'unnamed'}": ${warning.message}`);
    } else if (warning.triangle !== null && warning.triangle !== undefined) {
      this.focusScanTriangle(warning.triangle);
    }
  }

  markIssues() {
    const ids = new Set();
    for (const warning of this.check.answer?.warnings ?? []) {
      const pair = this.pairOfWarning(warning);
      if (pair) ids.add(pair.id);
    }
    markIssues(byTestId('markers'), ids);
  }

  // ---- save, load, open, suggest ----

  async save() {
    const state = this.state;
    byTestId('save').disabled = true;
    try {
      const answer = await api.save(model.toJson(state));
      this.savedState = state;
      this.banner.clear('save');
      this.showCheck(answer, state);
      this.status(
        `Saved ${state.pairs.length} marker${state.pairs.length === 1 ? '' : 's'} to ${answer.saved ?? this.fileName()}.`,
      );
      byTestId('save-status').textContent = 'saved';
    } catch (error) {
      this.banner.show('save', `Save: ${error.message}`);
      this.status('Not saved: see the message above.');
    } finally {
      byTestId('save').disabled = false;
      this.updateButtons();
    }
  }

  async load() {
    try {
      const json = await api.correspondences();
      const state = model.stateFrom(readCorrespondences(json, this.fileName()));
      this.savedState = state;
      this.replaceAll(state, 'load');
      this.banner.clear('file');
      this.status(`Loaded ${state.pairs.length} marker${state.pairs.length === 1 ? '' : 's'} from ${this.fileName()}.`);
    } catch (error) {
      this.banner.show('file', `Load: ${error.message}`);
    }
  }

  // A local JSON file. A file that is not JSON goes to /api/check as it is,
  // so that the banner shows the server's own account of it.
  async openFile(file) {
    const text = await file.text();
    let json;
    try {
      json = JSON.parse(text);
    } catch (parseError) {
      let message = `${file.name}: not valid JSON (${parseError.message})`;
      try {
        const answer = await request('POST', '/api/check', { body: text });
        if (answer.errors?.length > 0) message = `${file.name}: ${answer.errors.join('; ')}`;
      } catch (error) {
        message = `${file.name}: ${error.message}`;
      }
      this.banner.show('open', `Open: ${message}`);
      return;
    }
    try {
      const state = model.stateFrom(readCorrespondences(json, file.name));
      this.replaceAll(state, `open ${file.name}`);
      this.banner.clear('open');
      this.status(`Opened ${file.name}: ${state.pairs.length} markers (not saved yet).`);
    } catch (error) {
      this.banner.show('open', `Open: ${error.message}`);
    }
  }

  async suggest() {
    const button = byTestId('suggest');
    button.disabled = true;
    this.status('Asking the server for a suggestion…');
    try {
      const answer = await api.suggest(model.toJson(this.state));
      const state = model.stateFrom(readCorrespondences(answer, 'suggestion'), answer.unsure ?? []);
      this.replaceAll(state, 'suggestion');
      renderNotes(byTestId('notes-section'), byTestId('notes'), answer.notes ?? []);
      this.banner.clear('suggest');
      const unsure = (answer.unsure ?? []).length;
      this.status(
        `Suggested ${state.pairs.length} markers${unsure ? `, ${unsure} unsure (marked ?)` : ''}; Undo takes it back.`,
      );
    } catch (error) {
      this.banner.show('suggest', `Suggest: ${error.message}`);
      this.status('No suggestion: see the message above.');
    } finally {
      button.disabled = false;
    }
  }

  // ---- preview ----

  schedulePreview() {
    clearTimeout(this.preview.timer);
    this.preview.timer = setTimeout(() => this.runPreview(), PREVIEW_DELAY_MS);
  }

  async runPreview() {
    clearTimeout(this.preview.timer);
    const seq = ++this.preview.seq;
    const status = byTestId('preview-status');
    status.textContent = 'retargeting…';
    const started = performance.now();
    try {
      const buffer = await api.preview(model.toJson(this.state));
      if (seq !== this.preview.seq) return;
      const poses = parsePreview(buffer, this.scan.vertexCount);
      this.preview.poses = poses;
      const select = byTestId('preview-pose');
      const chosen = select.value;
      select.replaceChildren(...poses.map((pose, i) => new Option(pose.name, String(i))));
      const keep = poses.findIndex((pose) => pose.name === chosen);
      select.value = String(keep >= 0 ? keep : 0);
      select.disabled = poses.length === 0;
      this.showPose();
      this.banner.clear('preview');
      status.textContent = `${poses.length} pose${poses.length === 1 ? '' : 's'}, ${Math.round(performance.now() - started)} ms`;
    } catch (error) {
      if (seq !== this.preview.seq) return;
      this.banner.show('preview', `Preview: ${error.message}`);
      status.textContent = 'failed';
    }
  }

  showPose() {
    const pose = this.preview.poses[Number(byTestId('preview-pose').value)];
    if (!pose) return;
    const placeholder = byTestId('preview-placeholder');
    this.views.preview.setPositions(pose.positions, { refit: !placeholder.hidden }); // framed once, on the first
    this.views.preview.setMeshVisible(true);
    placeholder.hidden = true;
  }

  // ---- controls ----

  wireControls() {
    // Disabled in index.html until there is something to edit.
    for (const id of ['suggest', 'load', 'save', 'open-file', 'preview', 'preview-auto']) byTestId(id).disabled = false;
    byTestId('undo').addEventListener('click', () => this.history.undo());
    byTestId('redo').addEventListener('click', () => this.history.redo());
    byTestId('save').addEventListener('click', () => this.save());
    byTestId('load').addEventListener('click', () => this.load());
    byTestId('suggest').addEventListener('click', () => this.suggest());
    const fileInput = byTestId('open-file');
    fileInput.addEventListener('change', () => {
      const file = fileInput.files[0];
      fileInput.value = ''; // the same file can be opened again
      if (file) this.openFile(file);
    });
    byTestId('preview').addEventListener('click', () => this.runPreview());
    byTestId('preview-auto').addEventListener('change', (event) => {
      if (event.target.checked) this.schedulePreview();
    });
    byTestId('preview-pose').addEventListener('change', () => this.showPose());
    for (const name of ['template', 'scan', 'preview']) {
      byTestId(`${name}-reset`).addEventListener('click', () => this.views[name].resetView());
    }
    document.addEventListener('keydown', (event) => this.keyDown(event));
  }

  keyDown(event) {
    const typing = event.target.matches?.('input[type="text"], textarea');
    const control = event.ctrlKey || event.metaKey;
    const key = event.key.toLowerCase();
    if (control && !typing && (key === 'z' || key === 'y')) {
      event.preventDefault();
      if (key === 'y' || event.shiftKey) this.history.redo();
      else this.history.undo();
    } else if (event.key === 'Escape' && !typing) {
      this.clearPending();
      this.select(null);
      this.focusScanTriangle(null);
    } else if ((event.key === 'Delete' || event.key === 'Backspace') && !typing && this.selectedId !== null) {
      event.preventDefault();
      this.deletePair(this.selectedId);
    }
  }

  // ---- the test hook ----

  installHook() {
    window.scanimate = {
      // Resolved when both meshes are shown; rejected when they cannot be.
      ready: this.ready,
      // Client coordinates of triangle t's centroid in view 'template' or
      // 'scan' where a click picks it, or null (facing away, hidden, covered).
      screenOf: (view, t) => this.views[view]?.screenOf(t) ?? null,
      // The correspondences as they would be saved.
      pairs: () => model.toJson(this.state),
      // The warnings of the last finished check ([] before the first).
      warnings: () => this.check.answer?.warnings ?? [],
      // The last check answer, null before the first; checking: one is due.
      check: () =>
        this.check.answer
          ? { ...this.check.answer, checking: this.check.running || this.check.state !== this.state }
          : null,
      // '#rrggbb' of pair k's marker.
      markerColor: (k) => (this.state.pairs[k] ? hexToCss(markerColor(this.state.pairs[k].id)) : null),
      // The lines of the error banner.
      errors: () => this.banner.messages(),
      // A request through the page's own client; an error answer lands in
      // the banner like any other (source "request").
      request: async (method, path, body) => {
        try {
          const answer = await request(method, path, { body });
          this.banner.clear('request');
          return { ok: true, answer };
        } catch (error) {
          this.banner.show('request', `${method} ${path}: ${error.message}`);
          return { ok: false, status: error.status, error: error.message };
        }
      },
    };
  }
}

const app = new CorrespondApp();
app.start().catch((error) => {
  // A bug of the page: still say something rather than leave a blank page.
  app.banner.show('page', `The page failed: ${error.message}`);
  app.rejectReady(error);
});
