// One 3D viewport: a mesh in its own canvas with orbit and zoom, markers at
// triangle centroids, triangle picking by a click (not a drag). Renders on
// demand only: a scene of 300 K triangles redrawn sixty times a second for
// nothing would keep a laptop's fan on.

import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { OUTLINE_COLOR, SELECTED_OUTLINE_COLOR } from './colors.js';

// A press that moves further than this (CSS pixels) is a drag (orbit), not a click.
const CLICK_SLOP_PX = 4;
// Marker radius as a fraction of the mesh's bounding-sphere radius.
const MARKER_RADIUS = 0.022;

const srgb = new THREE.Color();

// Vertex colours are taken as linear by three.js: convert the sRGB ones.
function toLinear(colors) {
  const out = new Float32Array(colors.length);
  for (let i = 0; i < colors.length; i += 3) {
    srgb.setRGB(colors[i], colors[i + 1], colors[i + 2], THREE.SRGBColorSpace);
    out[i] = srgb.r;
    out[i + 1] = srgb.g;
    out[i + 2] = srgb.b;
  }
  return out;
}

export class MeshView {
  // host: an element sized by the page's CSS; onPick(hit, event) is called
  // for a click with hit = {triangle}, {marker: index} or null.
  constructor(host, { onPick = () => {} } = {}) {
    this.host = host;
    this.onPick = onPick;
    this.renderer = new THREE.WebGLRenderer({ antialias: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.canvas = this.renderer.domElement;
    host.appendChild(this.canvas);

    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0x2a2e35);
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.01, 100);
    this.scene.add(this.camera);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x4a4a55, 1.7));
    // A head light, up and to the right of the eye, so that whatever faces
    // the camera is lit and the shading still shows the shape.
    const key = new THREE.DirectionalLight(0xffffff, 1.8);
    key.position.set(0.6, 0.8, 0);
    key.target.position.set(0, 0, -1);
    this.camera.add(key, key.target);

    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.addEventListener('change', () => this.requestRender());
    this.controls.addEventListener('start', () => (this.userMoved = true));
    this.userMoved = false;

    this.raycaster = new THREE.Raycaster();
    this.mesh = null;
    this.positions = null; // Float32Array(3n), as drawn
    this.indices = null; // Uint32Array(3m)
    this.markerRadius = 0.01;
    this.markerFill = null; // InstancedMesh, one instance per marker
    this.markerOutline = null;
    this.markerCapacity = 0;
    this.markerTriangles = []; // triangle of each marker instance
    this.markersShown = null; // the markers last drawn, to skip redundant frames
    this.overlays = {}; // name -> Mesh of one highlighted triangle
    this.frame = 0;

    let down = null;
    this.canvas.addEventListener('pointerdown', (event) => {
      down = event.button === 0 ? { x: event.clientX, y: event.clientY } : null;
    });
    this.canvas.addEventListener('pointerup', (event) => {
      if (event.button !== 0 || down === null) return;
      const moved = Math.hypot(event.clientX - down.x, event.clientY - down.y);
      down = null;
      if (moved <= CLICK_SLOP_PX) this.onPick(this.pick(event.clientX, event.clientY), event);
    });
    new ResizeObserver(() => this.resize()).observe(host);
    this.resize();
  }

  // Shows a mesh. positions Float32Array(3n), indices Uint32Array(3m); colours
  // in sRGB 0..1, either triangleColors Float32Array(3m) (then the geometry
  // is non-indexed, flat shaded, each triangle its own colour) or
  // vertexColors Float32Array(3n) (indexed, smooth shaded).
  setMesh(positions, indices, { triangleColors = null, vertexColors = null } = {}) {
    if (this.mesh) {
      this.scene.remove(this.mesh);
      this.mesh.geometry.dispose();
    }
    this.positions = positions;
    this.indices = indices;
    this.perTriangle = triangleColors !== null;
    const geometry = new THREE.BufferGeometry();
    if (this.perTriangle) {
      const m = indices.length / 3;
      const flatPositions = new Float32Array(9 * m);
      const flatColors = new Float32Array(9 * m);
      const linear = toLinear(triangleColors);
      for (let t = 0; t < m; ++t) {
        for (let corner = 0; corner < 3; ++corner) {
          const v = indices[3 * t + corner];
          const out = 9 * t + 3 * corner;
          flatPositions.set(positions.subarray(3 * v, 3 * v + 3), out);
          flatColors.set(linear.subarray(3 * t, 3 * t + 3), out);
        }
      }
      geometry.setAttribute('position', new THREE.BufferAttribute(flatPositions, 3));
      geometry.setAttribute('color', new THREE.BufferAttribute(flatColors, 3));
    } else {
      geometry.setAttribute('position', new THREE.BufferAttribute(positions.slice(), 3));
      geometry.setIndex(new THREE.BufferAttribute(indices, 1));
      geometry.setAttribute('color', new THREE.BufferAttribute(toLinear(vertexColors), 3));
    }
    geometry.computeVertexNormals();
    geometry.computeBoundingSphere();
    const material = new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide });
    this.mesh = new THREE.Mesh(geometry, material);
    this.scene.add(this.mesh);
    this.markerRadius = Math.max(geometry.boundingSphere.radius * MARKER_RADIUS, 1e-6);
    this.userMoved = false;
    this.fit();
  }

  // Replaces the vertex colours (indexed meshes only), e.g. when a
  // component is fixed.
  setVertexColors(vertexColors) {
    const attribute = this.mesh.geometry.getAttribute('color');
    attribute.array.set(toLinear(vertexColors));
    attribute.needsUpdate = true;
    this.requestRender();
  }

  // Moves the vertices (indexed meshes only): a preview pose. With refit,
  // frames them unless the user has moved the camera; without, the camera
  // stays, so that poses compare.
  setPositions(positions, { refit = false } = {}) {
    this.positions = positions;
    const geometry = this.mesh.geometry;
    geometry.getAttribute('position').array.set(positions);
    geometry.getAttribute('position').needsUpdate = true;
    geometry.computeVertexNormals();
    geometry.computeBoundingSphere();
    geometry.computeBoundingBox();
    if (refit && !this.userMoved) this.fit();
    this.requestRender();
  }

  setMeshVisible(visible) {
    if (this.mesh && this.mesh.visible !== visible) {
      this.mesh.visible = visible;
      this.requestRender();
    }
  }

  // Frames the mesh from the front (+z, y up).
  fit() {
    if (!this.mesh) return;
    const sphere = this.mesh.geometry.boundingSphere;
    const vertical = THREE.MathUtils.degToRad(this.camera.fov) / 2;
    const horizontal = Math.atan(Math.tan(vertical) * this.camera.aspect);
    const distance = (sphere.radius / Math.sin(Math.min(vertical, horizontal))) * 1.02;
    this.camera.near = distance / 100;
    this.camera.far = distance * 20;
    this.camera.position.copy(sphere.center).add(new THREE.Vector3(0, 0, distance));
    this.camera.updateProjectionMatrix();
    this.controls.target.copy(sphere.center);
    this.controls.update();
    this.requestRender();
  }

  resetView() {
    this.userMoved = false;
    this.fit();
  }

  resize() {
    const width = Math.max(1, this.host.clientWidth);
    const height = Math.max(1, this.host.clientHeight);
    this.renderer.setSize(width, height);
    this.camera.aspect = width / height;
    this.camera.updateProjectionMatrix();
    if (!this.userMoved) this.fit();
    this.render();
  }

  requestRender() {
    if (this.frame) return;
    this.frame = requestAnimationFrame(() => {
      this.frame = 0;
      this.render();
    });
  }

  render() {
    this.renderer.render(this.scene, this.camera);
  }

  // Centroid and unit normal of triangle t, as now drawn.
  triangleFrame(t) {
    const p = this.positions;
    const corner = (k) => {
      const v = this.indices[3 * t + k];
      return new THREE.Vector3(p[3 * v], p[3 * v + 1], p[3 * v + 2]);
    };
    const a = corner(0);
    const b = corner(1);
    const c = corner(2);
    const centroid = a.clone().add(b).add(c).divideScalar(3);
    const normal = b.clone().sub(a).cross(c.clone().sub(a));
    const length = normal.length();
    return { centroid, normal: length > 0 ? normal.divideScalar(length) : normal };
  }

  // Markers: [{triangle, color (0xRRGGBB), selected, large}], drawn as
  // small spheres lifted off the surface by half their radius, each with a
  // dark outline (a yellow one when selected); selected and large ones are
  // half as large again.
  setMarkers(markers) {
    // Unchanged markers need no new frame (software rendering of 300 K
    // triangles takes a good fraction of a second).
    const same = (a, b) =>
      a.triangle === b.triangle && a.color === b.color && a.selected === b.selected && a.large === b.large;
    if (
      this.markersShown &&
      this.markersShown.length === markers.length &&
      markers.every((m, i) => same(m, this.markersShown[i]))
    )
      return;
    this.markersShown = markers.map((m) => ({ ...m }));
    if (!this.markerFill || markers.length > this.markerCapacity) {
      this.growMarkers(Math.max(markers.length, 2 * this.markerCapacity, 16));
    }
    const matrix = new THREE.Matrix4();
    const scale = new THREE.Vector3();
    const noRotation = new THREE.Quaternion();
    const color = new THREE.Color();
    this.markerTriangles = [];
    markers.forEach((marker, i) => {
      const { centroid, normal } = this.triangleFrame(marker.triangle);
      const radius = this.markerRadius * (marker.selected || marker.large ? 1.5 : 1);
      const center = centroid.addScaledVector(normal, radius * 0.5);
      matrix.compose(center, noRotation, scale.setScalar(radius));
      this.markerFill.setMatrixAt(i, matrix);
      this.markerFill.setColorAt(i, color.setHex(marker.color));
      matrix.compose(center, noRotation, scale.setScalar(radius * 1.3));
      this.markerOutline.setMatrixAt(i, matrix);
      this.markerOutline.setColorAt(i, color.setHex(marker.selected ? SELECTED_OUTLINE_COLOR : OUTLINE_COLOR));
      this.markerTriangles.push(marker.triangle);
    });
    for (const instanced of [this.markerFill, this.markerOutline]) {
      instanced.count = markers.length;
      instanced.instanceMatrix.needsUpdate = true;
      if (instanced.instanceColor) instanced.instanceColor.needsUpdate = true;
      instanced.computeBoundingSphere();
    }
    this.requestRender();
  }

  growMarkers(capacity) {
    for (const old of [this.markerFill, this.markerOutline]) {
      if (old) {
        this.scene.remove(old);
        old.dispose();
      }
    }
    const sphere = new THREE.SphereGeometry(1, 16, 12);
    // Unlit, so that a marker shows exactly its colour (the test looks for it).
    this.markerFill = new THREE.InstancedMesh(sphere, new THREE.MeshBasicMaterial(), capacity);
    // The outline is the back faces of a larger sphere: a dark rim around the fill.
    this.markerOutline = new THREE.InstancedMesh(
      sphere,
      new THREE.MeshBasicMaterial({ side: THREE.BackSide }),
      capacity,
    );
    for (const instanced of [this.markerFill, this.markerOutline]) {
      instanced.count = 0;
      instanced.frustumCulled = false;
      this.scene.add(instanced);
    }
    this.markerCapacity = capacity;
  }

  // Highlights one triangle (or none when triangle is null) under `name`
  // ("pending", "focus"), drawn over the mesh in `color`.
  setOverlay(name, triangle, color) {
    let overlay = this.overlays[name];
    if (triangle === null || triangle === undefined) {
      if (overlay && overlay.visible) {
        overlay.visible = false;
        this.requestRender();
      }
      return;
    }
    if (!overlay) {
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(9), 3));
      const material = new THREE.MeshBasicMaterial({
        color,
        side: THREE.DoubleSide,
        polygonOffset: true, // drawn in front of the triangle it covers
        polygonOffsetFactor: -2,
        polygonOffsetUnits: -2,
      });
      overlay = this.overlays[name] = new THREE.Mesh(geometry, material);
      overlay.frustumCulled = false;
      this.scene.add(overlay);
    }
    const position = overlay.geometry.getAttribute('position');
    for (let corner = 0; corner < 3; ++corner) {
      const v = this.indices[3 * triangle + corner];
      position.setXYZ(corner, this.positions[3 * v], this.positions[3 * v + 1], this.positions[3 * v + 2]);
    }
    position.needsUpdate = true;
    overlay.visible = true;
    this.requestRender();
  }

  // What a click at client coordinates (x, y) hits: {marker: index},
  // {triangle} or null; the nearer of a marker and the mesh wins.
  pick(x, y) {
    if (!this.mesh) return null;
    const rect = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((x - rect.left) / rect.width) * 2 - 1, -((y - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(ndc, this.camera);
    const surface = this.raycaster.intersectObject(this.mesh, false)[0];
    const marker =
      this.markerFill && this.markerFill.count > 0
        ? this.raycaster.intersectObject(this.markerFill, false)[0]
        : undefined;
    if (marker && (!surface || marker.distance <= surface.distance)) return { marker: marker.instanceId };
    return surface ? { triangle: surface.faceIndex } : null;
  }

  // Client coordinates {x, y} (whole pixels) of triangle t's centroid as now
  // drawn, where a click would pick that very triangle: it faces the camera,
  // lies in the viewport, and no marker, other triangle or page element
  // covers it. Null otherwise.
  screenOf(t) {
    if (!this.mesh || !(t >= 0 && t < this.indices.length / 3)) return null;
    const { centroid, normal } = this.triangleFrame(t);
    const toEye = this.camera.position.clone().sub(centroid);
    if (normal.dot(toEye) <= 0) return null;
    const ndc = centroid.clone().project(this.camera);
    if (Math.abs(ndc.x) > 0.98 || Math.abs(ndc.y) > 0.98 || Math.abs(ndc.z) > 1) return null;
    const rect = this.canvas.getBoundingClientRect();
    const x = Math.round(rect.left + ((ndc.x + 1) / 2) * rect.width);
    const y = Math.round(rect.top + ((1 - ndc.y) / 2) * rect.height);
    if (document.elementFromPoint(x, y) !== this.canvas) return null;
    const hit = this.pick(x, y);
    return hit && hit.triangle === t ? { x, y } : null;
  }
}
