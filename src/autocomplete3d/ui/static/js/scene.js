// The 3D view: scene from `hello`, the drone camera (FPV), chase and map views, trail and
// world-anchored overlays (suggested helix, exact fitted preview, completion, change points).
// Everything lives in `world`, a group in ENU metres (x east, y north, z up).
import * as THREE from "three";

const SKY = 0xa9cbe8;
const GROUND = 0x7c8170;
const EDGE = 0x111827;
const TRAIL_MAX = 6000;
const VIEWS = ["FPV", "chase", "map"];

const enu = (p) => new THREE.Vector3(p[0], p[1], p[2]);

function stripeTexture(color) {
  const c = document.createElement("canvas");
  c.width = c.height = 64;
  const g = c.getContext("2d");
  const base = new THREE.Color(color);
  g.fillStyle = `#${base.getHexString()}`;
  g.fillRect(0, 0, 64, 64);
  g.fillStyle = `#${base.clone().multiplyScalar(0.72).getHexString()}`;
  g.fillRect(0, 0, 32, 32);
  g.fillRect(32, 32, 32, 32);
  const tex = new THREE.CanvasTexture(c);
  tex.wrapS = tex.wrapT = THREE.RepeatWrapping;
  tex.colorSpace = THREE.SRGBColorSpace;
  return tex;
}

function groundTexture() {
  const c = document.createElement("canvas");
  c.width = c.height = 256;
  const g = c.getContext("2d");
  g.fillStyle = `#${new THREE.Color(GROUND).getHexString()}`;
  g.fillRect(0, 0, 256, 256);
  g.strokeStyle = "rgba(40,45,35,0.55)";
  g.lineWidth = 2;
  for (let i = 0; i <= 256; i += 25.6) {
    g.beginPath(); g.moveTo(i, 0); g.lineTo(i, 256); g.stroke();
    g.beginPath(); g.moveTo(0, i); g.lineTo(256, i); g.stroke();
  }
  g.strokeStyle = "rgba(25,28,20,0.9)";
  g.lineWidth = 4;
  g.strokeRect(0, 0, 256, 256);
  const tex = new THREE.CanvasTexture(c);
  tex.wrapS = tex.wrapT = THREE.RepeatWrapping;
  tex.repeat.set(40, 40); // one tile = 10 m, thin lines every 1 m
  tex.anisotropy = 4;
  tex.colorSpace = THREE.SRGBColorSpace;
  return tex;
}

function poseMatrix(pose) {
  const R = pose.rotation;
  const p = pose.position;
  return new THREE.Matrix4().set(
    R[0][0], R[0][1], R[0][2], p[0],
    R[1][0], R[1][1], R[1][2], p[1],
    R[2][0], R[2][1], R[2][2], p[2],
    0, 0, 0, 1);
}

/** Mesh + edges of one primitive (dict from the scene JSON), in its local frame. */
function primitiveObject(prim, color) {
  let geom;
  let repeat;
  if (prim.kind === "cylinder") {
    geom = new THREE.CylinderGeometry(prim.radius, prim.radius, prim.height, 48, 1);
    geom.rotateX(Math.PI / 2).translate(0, 0, prim.height / 2);
    repeat = [Math.round(Math.PI * prim.radius), prim.height / 2];
  } else if (prim.kind === "cone") {
    geom = new THREE.ConeGeometry(prim.base_radius, prim.height, 48, 1);
    geom.rotateX(Math.PI / 2).translate(0, 0, prim.height / 2);
    repeat = [Math.round(Math.PI * prim.base_radius), prim.height / 2];
  } else {
    geom = new THREE.BoxGeometry(prim.size_x, prim.size_y, prim.size_z);
    geom.translate(0, 0, prim.size_z / 2);
    repeat = [Math.max(prim.size_x, prim.size_y) / 2, prim.size_z / 2];
  }
  const tex = stripeTexture(color);
  tex.repeat.set(repeat[0], repeat[1]);
  const group = new THREE.Group();
  group.matrixAutoUpdate = false;
  group.matrix.copy(poseMatrix(prim.pose));
  group.add(new THREE.Mesh(geom, new THREE.MeshLambertMaterial({ map: tex })));
  const edges = new THREE.LineSegments(new THREE.EdgesGeometry(geom, 20),
    new THREE.LineBasicMaterial({ color: EDGE }));
  group.add(edges);
  return group;
}

/** Canonical helix of a class, axis +z, about 1 m across (thesis eqs. 3.2, 3.4, 3.5). */
export function helixPoints(shape, n = 160) {
  const pts = [];
  const turns = 2;
  for (let i = 0; i <= n; i++) {
    const u = i / n;
    const t = u * turns * 2 * Math.PI;
    const z = u * 1.0;
    if (shape === "cone") {
      const r = 0.6 * Math.exp(-0.12 * t);
      pts.push(new THREE.Vector3(r * Math.cos(t), r * Math.sin(t), z));
    } else if (shape === "box") {
      const s = (2 * t) / Math.PI; // the thesis's parameter runs 4 sides per 2 pi
      const tri = (v) => Math.max(-1, Math.min(1, (4 / Math.PI) * Math.asin(v)));
      const x = 0.55 * tri(Math.sin((Math.PI * s) / 4 + Math.PI / 4));
      const y = 0.42 * -tri(Math.cos((Math.PI * s) / 4 + Math.PI / 4));
      pts.push(new THREE.Vector3(x, y, z));
    } else {
      pts.push(new THREE.Vector3(0.5 * Math.cos(t), 0.5 * Math.sin(t), z));
    }
  }
  return pts;
}

function tube(points, radius, color, opacity = 1) {
  const curve = new THREE.CatmullRomCurve3(points);
  const geom = new THREE.TubeGeometry(curve, Math.min(600, points.length * 2), radius, 6, false);
  const mat = new THREE.MeshBasicMaterial({ color, transparent: opacity < 1, opacity,
                                            depthWrite: opacity >= 1 });
  return new THREE.Mesh(geom, mat);
}

function disposeTree(obj) {
  obj.traverse((o) => {
    o.geometry?.dispose();
    if (o.material) (Array.isArray(o.material) ? o.material : [o.material]).forEach((m) => {
      m.map?.dispose(); m.dispose();
    });
  });
}

function droneModel() {
  const g = new THREE.Group();
  const dark = new THREE.MeshLambertMaterial({ color: 0x1f2937 });
  g.add(new THREE.Mesh(new THREE.BoxGeometry(0.32, 0.32, 0.08), dark));
  const rotor = new THREE.MeshLambertMaterial({ color: 0xe5e7eb });
  for (const [x, y] of [[0.22, 0.22], [0.22, -0.22], [-0.22, 0.22], [-0.22, -0.22]]) {
    const r = new THREE.Mesh(new THREE.CylinderGeometry(0.12, 0.12, 0.02, 20), rotor);
    r.rotateX(Math.PI / 2);
    r.position.set(x, y, 0.05);
    g.add(r);
  }
  const nose = new THREE.Mesh(new THREE.BoxGeometry(0.12, 0.06, 0.06),
    new THREE.MeshLambertMaterial({ color: 0xdc2626 }));
  nose.position.set(0.2, 0, 0);
  g.add(nose);
  return g;
}

export class World3D {
  constructor(container) {
    this.container = container;
    this.renderer = new THREE.WebGLRenderer({ antialias: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    this.renderer.xr.enabled = true;
    this.renderer.xr.setReferenceSpaceType("local");
    container.appendChild(this.renderer.domElement);

    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(SKY);
    this.scene.fog = new THREE.Fog(SKY, 60, 220);
    this.scene.add(new THREE.HemisphereLight(0xf1f5ff, 0x4b4f3f, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(40, 80, 30);
    this.scene.add(sun);

    this.world = new THREE.Group(); // ENU -> three's y-up
    this.world.rotation.x = -Math.PI / 2;
    this.scene.add(this.world);

    // drone rig (ENU, yaw about z) -> head (y-up, looking along body x) -> FPV camera
    this.rig = new THREE.Group();
    this.head = new THREE.Group();
    this.head.quaternion.setFromRotationMatrix(new THREE.Matrix4().makeBasis(
      new THREE.Vector3(0, -1, 0), new THREE.Vector3(0, 0, 1), new THREE.Vector3(-1, 0, 0)));
    this.fpv = new THREE.PerspectiveCamera(58.5, 4 / 3, 0.05, 400);
    this.head.add(this.fpv);
    this.rig.add(this.head);
    this.world.add(this.rig);
    this.drone = droneModel();
    this.rig.add(this.drone);

    this.chase = new THREE.PerspectiveCamera(60, 4 / 3, 0.1, 500);
    this.map = new THREE.PerspectiveCamera(50, 4 / 3, 0.1, 600);
    this.viewIndex = 0;

    this.sceneGroup = new THREE.Group();
    this.overlays = new THREE.Group();
    this.world.add(this.sceneGroup, this.overlays);
    this.icon = null;
    this.preview = null;
    this.completion = null;

    const trailGeom = new THREE.BufferGeometry();
    trailGeom.setAttribute("position", new THREE.BufferAttribute(new Float32Array(TRAIL_MAX * 3), 3));
    trailGeom.setDrawRange(0, 0);
    this.trail = new THREE.Line(trailGeom, new THREE.LineBasicMaterial({ color: 0xfde047 }));
    this.trail.frustumCulled = false;
    this.trailCount = 0;
    this.world.add(this.trail);

    this.cpGeom = new THREE.OctahedronGeometry(0.18);
    this.cpMat = new THREE.MeshBasicMaterial({ color: 0xf8fafc });
    this.changePoints = new THREE.Group();
    this.world.add(this.changePoints);

    this.kin = null; // last state for extrapolation
    this.frames = 0;
    window.addEventListener("resize", () => this.resize());
    this.resize();
  }

  resize() {
    const W = window.innerWidth;
    const H = window.innerHeight;
    const h = Math.floor(Math.min(H, (W * 3) / 4));
    this.renderer.setSize(Math.floor((h * 4) / 3), h);
  }

  get viewName() { return VIEWS[this.viewIndex]; }

  cycleView() {
    this.viewIndex = (this.viewIndex + 1) % VIEWS.length;
    return this.viewName;
  }

  build(hello) {
    for (const c of [...this.sceneGroup.children]) { this.sceneGroup.remove(c); disposeTree(c); }
    this.colors = hello.colors;
    const ground = new THREE.Mesh(new THREE.PlaneGeometry(400, 400),
      new THREE.MeshLambertMaterial({ map: groundTexture() }));
    ground.position.z = hello.scene.ground_z;
    this.sceneGroup.add(ground);
    for (const prim of hello.scene.primitives) {
      this.sceneGroup.add(primitiveObject(prim, this.colors[prim.kind]));
    }
    this.fpv.fov = hello.vehicle.camera_vfov_deg;
    this.fpv.updateProjectionMatrix();
    this.clearTrail();
    this.setSuggestion(null);
    this.setCompletion(null);
    this.clearChangePoints();
  }

  clearTrail() {
    this.trailCount = 0;
    this.trail.geometry.setDrawRange(0, 0);
  }

  clearChangePoints() {
    for (const c of [...this.changePoints.children]) this.changePoints.remove(c);
  }

  addTrail(p) {
    const a = this.trail.geometry.attributes.position;
    if (this.trailCount > 0) {
      const i = (this.trailCount - 1) * 3;
      const d = Math.hypot(a.array[i] - p[0], a.array[i + 1] - p[1], a.array[i + 2] - p[2]);
      if (d < 0.1) return;
    }
    if (this.trailCount >= TRAIL_MAX) { // drop the oldest half
      a.array.copyWithin(0, (TRAIL_MAX / 2) * 3);
      this.trailCount = TRAIL_MAX / 2;
    }
    a.array.set(p, this.trailCount * 3);
    this.trailCount++;
    a.needsUpdate = true;
    this.trail.geometry.setDrawRange(0, this.trailCount);
  }

  setState(s, now) {
    this.kin = { p: s.position, v: s.velocity, yaw: s.yaw, r: s.yaw_rate, t: now };
    this.addTrail(s.position);
    for (const cp of s.change_points) {
      const m = new THREE.Mesh(this.cpGeom, this.cpMat);
      m.position.copy(enu(cp));
      this.changePoints.add(m);
    }
  }

  setSuggestion(msg) {
    for (const o of [this.icon, this.preview]) if (o) { o.parent.remove(o); disposeTree(o); }
    this.icon = this.preview = null;
    if (!msg || !msg.active) return;
    const color = this.colors[msg.shape] || "#ffffff";
    if (msg.preview.length >= 2) {
      this.preview = tube(msg.preview.map(enu), 0.05, color, 0.6);
      this.overlays.add(this.preview);
    }
    // the helix of the class, shown ahead of the drone with its axis up and its start
    // heading along the nearest of the 8 display orientations (deg anticlockwise from east)
    // icon (at the drone, heading) -> tilt (axis leaning 35 deg toward the camera, so the
    // loops show) -> spin (heading of the display orientation relative to the drone)
    this.icon = new THREE.Group();
    this.iconTilt = new THREE.Group();
    this.iconTilt.rotation.y = -0.6;
    this.iconSpin = new THREE.Group();
    const helix = tube(helixPoints(msg.shape), 0.035, color);
    helix.position.z = -0.5;
    const arrow = new THREE.Mesh(new THREE.ConeGeometry(0.09, 0.25, 12),
      new THREE.MeshBasicMaterial({ color }));
    arrow.position.set(0.5, 0.12, -0.5); // cone points +y: the helix's start tangent
    this.iconSpin.add(helix, arrow);
    this.iconTilt.add(this.iconSpin);
    this.icon.add(this.iconTilt);
    this.iconHeading = THREE.MathUtils.degToRad((msg.display_angle_deg || 0) - 90);
    this.icon.scale.setScalar(0.8);
    this.overlays.add(this.icon);
  }

  setCompletion(msg) {
    if (this.completion) { this.overlays.remove(this.completion); disposeTree(this.completion); }
    this.completion = null;
    if (!msg || !msg.active || msg.path.length < 2) return;
    const color = new THREE.Color(this.colors[msg.shape] || "#ffffff").lerp(new THREE.Color(0xffffff), 0.35);
    this.completion = tube(msg.path.map(enu), 0.1, color);
    this.overlays.add(this.completion);
  }

  _placeDrone(now) {
    const k = this.kin;
    if (!k) return;
    const dt = Math.min(0.1, Math.max(0, (now - k.t) / 1000)); // extrapolate between states
    this.rig.position.set(k.p[0] + k.v[0] * dt, k.p[1] + k.v[1] * dt, k.p[2] + k.v[2] * dt);
    this.rig.rotation.z = k.yaw + k.r * dt;
  }

  activeCamera() {
    if (this.renderer.xr.isPresenting || this.viewName === "FPV") return this.fpv;
    return this.viewName === "chase" ? this.chase : this.map;
  }

  render(now) {
    this._placeDrone(now);
    this.world.updateMatrixWorld(true);
    const p = new THREE.Vector3();
    this.rig.getWorldPosition(p);
    const yaw = this.rig.rotation.z;
    const toThree = (x, y, z) => new THREE.Vector3(x, z, -y);
    if (this.viewName === "chase") {
      const e = this.rig.position;
      this.chase.position.copy(toThree(e.x - 7 * Math.cos(yaw), e.y - 7 * Math.sin(yaw), e.z + 6));
      this.chase.lookAt(p);
    } else if (this.viewName === "map") {
      const e = this.rig.position;
      this.map.up.set(0, 0, -1);
      this.map.position.copy(toThree(e.x, e.y - 0.01, e.z + 30));
      this.map.lookAt(p);
    }
    if (this.icon) { // keep the icon 3.5 m ahead of the drone, 0.7 m up
      const e = this.rig.position;
      this.icon.position.set(e.x + 3.5 * Math.cos(yaw), e.y + 3.5 * Math.sin(yaw), e.z + 0.7);
      this.icon.rotation.z = yaw;
      this.iconSpin.rotation.z = this.iconHeading - yaw;
    }
    const cam = this.activeCamera();
    this.drone.visible = cam !== this.fpv;
    this.renderer.render(this.scene, cam);
    this.frames++;
  }
}
