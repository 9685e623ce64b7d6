// Mouse work on the picture: grabbing the cloth (raycast to the nearest particle, drag it on a
// plane facing the camera, release) and moving or resizing the selected obstacle with
// TransformControls, sending updates while dragging.
import * as THREE from 'three';
import { TransformControls } from 'three/addons/controls/TransformControls.js';
import { command } from './protocol.js';

const DRAG_UPDATE_MS = 1000 / 60; // at most one grab or update_obstacle per display frame

export class Interaction {
  constructor(view, connection, onSelect) {
    this.view = view;
    this.connection = connection;
    this.onSelect = onSelect;
    this.raycaster = new THREE.Raycaster();
    this.pointer = new THREE.Vector2();
    this.grab = null; // {cloth, particle, plane}
    this.lastSent = 0;
    this.selected = null; // obstacle id

    this.transform = new TransformControls(view.camera, view.renderer.domElement);
    this.transform.setSize(0.8);
    view.scene.add(this.transform.getHelper());
    this.transform.addEventListener('dragging-changed', (e) => {
      view.orbit.enabled = !e.value;
      const mesh = this.transform.object;
      if (mesh) mesh.userData.dragging = e.value;
      if (!e.value) this.sendObstacle(true);
    });
    this.transform.addEventListener('objectChange', () => this.sendObstacle(false));

    const canvas = view.renderer.domElement;
    canvas.addEventListener('pointerdown', (e) => this.pointerDown(e));
    canvas.addEventListener('pointermove', (e) => this.pointerMove(e));
    window.addEventListener('pointerup', () => this.pointerUp());
  }

  setPointer(event) {
    const rect = this.view.renderer.domElement.getBoundingClientRect();
    this.pointer.set(((event.clientX - rect.left) / rect.width) * 2 - 1, -((event.clientY - rect.top) / rect.height) * 2 + 1);
    this.raycaster.setFromCamera(this.pointer, this.view.camera);
  }

  pointerDown(event) {
    if (event.button !== 0) return;
    const picked = this.pick(event);
    if (picked.cloth) this.startGrab(picked.cloth);
    else if (picked.obstacle) this.select(picked.obstacle.object.userData.obstacleId);
  }

  /**
   * What a press at the event's point acts on: {gizmo: true} while the obstacle gizmo has the
   * pointer, otherwise the nearer of the cloth and obstacle hits under it ({cloth} or {obstacle},
   * three.js intersections), or {} over nothing.
   */
  pick(event) {
    if (this.transform.dragging || this.transform.axis) return { gizmo: true };
    this.setPointer(event);
    const obstacleHit = this.raycaster.intersectObjects([...this.view.obstacles.values()], false)[0];
    for (const mesh of this.view.pickables()) mesh.geometry.computeBoundingSphere();
    const clothHit = this.raycaster.intersectObjects(this.view.pickables(), false)[0];
    if (clothHit && (!obstacleHit || clothHit.distance <= obstacleHit.distance)) return { cloth: clothHit };
    return obstacleHit ? { obstacle: obstacleHit } : {};
  }

  startGrab(hit) {
    const clothId = hit.object.userData.clothId;
    const positions = hit.object.geometry.attributes.position.array;
    // The nearest of the hit triangle's three vertices, named by its lattice index.
    let vertex = hit.face.a;
    let best = Infinity;
    for (const k of [hit.face.a, hit.face.b, hit.face.c]) {
      const d = hit.point.distanceToSquared(new THREE.Vector3(positions[3 * k], positions[3 * k + 1], positions[3 * k + 2]));
      if (d < best) {
        best = d;
        vertex = k;
      }
    }
    const particle = this.view.particleOf(clothId, vertex);
    const normal = this.view.camera.getWorldDirection(new THREE.Vector3()).negate();
    this.grab = { cloth: clothId, particle, plane: new THREE.Plane().setFromNormalAndCoplanarPoint(normal, hit.point) };
    this.view.orbit.enabled = false;
    this.connection.post(command('grab', { cloth: clothId, particle, target: hit.point.toArray() }));
  }

  pointerMove(event) {
    if (!this.grab) return;
    const now = performance.now();
    if (now - this.lastSent < DRAG_UPDATE_MS) return;
    this.setPointer(event);
    const target = new THREE.Vector3();
    if (!this.raycaster.ray.intersectPlane(this.grab.plane, target)) return;
    this.lastSent = now;
    this.connection.post(command('grab', { cloth: this.grab.cloth, particle: this.grab.particle, target: target.toArray() }));
  }

  pointerUp() {
    if (!this.grab) return;
    this.connection.post(command('release', { cloth: this.grab.cloth, particle: this.grab.particle }));
    this.grab = null;
    this.view.orbit.enabled = true;
  }

  /** Selects an obstacle (or none) for TransformControls. */
  select(id) {
    this.selected = id;
    const mesh = id === null ? null : this.view.obstacles.get(id);
    if (mesh && mesh.userData.shape !== 'plane') this.transform.attach(mesh);
    else this.transform.detach();
    this.onSelect(id);
  }

  setMode(mode) {
    this.transform.setMode(mode);
  }

  // The dragged mesh's pose and size, as update_obstacle fields.
  sendObstacle(force) {
    const mesh = this.transform.object;
    if (!mesh) return;
    const now = performance.now();
    if (!force && now - this.lastSent < DRAG_UPDATE_MS) return;
    this.lastSent = now;
    const fields = { obstacle: mesh.userData.obstacleId, center: mesh.position.toArray() };
    if (mesh.userData.shape === 'sphere') {
      fields.radius = Math.max(1e-3, (Math.abs(mesh.scale.x) + Math.abs(mesh.scale.y) + Math.abs(mesh.scale.z)) / 3);
      mesh.scale.setScalar(fields.radius);
    } else if (mesh.userData.shape === 'cylinder') {
      // Its mesh is the unit cylinder scaled (R, H, R): a round one keeps the mean of x and z.
      fields.radius = Math.max(1e-3, (Math.abs(mesh.scale.x) + Math.abs(mesh.scale.z)) / 2);
      fields.half_height = Math.max(1e-3, Math.abs(mesh.scale.y));
      mesh.scale.set(fields.radius, fields.half_height, fields.radius);
      fields.orientation = mesh.quaternion.toArray();
    } else {
      fields.half_extents = mesh.scale.toArray().map((s) => Math.max(1e-3, Math.abs(s)));
      fields.orientation = mesh.quaternion.toArray();
    }
    this.connection.post(command('update_obstacle', fields));
  }
}
