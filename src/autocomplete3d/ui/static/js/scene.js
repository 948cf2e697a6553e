// The 3D view: scene from `hello`, the drone camera (FPV), chase and map views (and an
// overview for the study's briefing), trail and world-anchored overlays (suggested helix,
// exact fitted preview, completion, change points). Everything lives in `world`, a group in
// ENU metres (x east, y north, z up).
// In FPV the overlays help rather than hide: the preview is drawn from PREVIEW_LEAD_M ahead of
// the drone on (never from the camera), solid where visible and faint where an obstacle hides
// it; the helix icon is drawn over everything, nearer when the obstacle ahead is close; change
// points are dots of a constant size on screen.
import * as THREE from "three";

const SKY = 0xa9cbe8;
const GROUND = 0x7c8170;
const EDGE = 0x111827;
const TRAIL_MAX = 6000;
const VIEWS = ["FPV", "chase", "map"];
const PREVIEW_LEAD_M = 1.5; // the preview starts this far along it from the drone
const RADIAL = 6; // radial segments of the preview tube
const CP_MAX = 1024; // change-point markers kept
const CP_SIZE_PX = 9;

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
  const geom = new THREE.TubeGeometry(curve, Math.min(600, points.length * 2), radius, RADIAL, false);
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

    // change points: round dots of CP_SIZE_PX on screen, however near or far
    const cpGeom = new THREE.BufferGeometry();
    cpGeom.setAttribute("position", new THREE.BufferAttribute(new Float32Array(CP_MAX * 3), 3));
    cpGeom.setDrawRange(0, 0);
    const dot = document.createElement("canvas");
    dot.width = dot.height = 32;
    const g = dot.getContext("2d");
    g.fillStyle = "#f8fafc"; g.strokeStyle = "#0f172a"; g.lineWidth = 5;
    g.beginPath(); g.arc(16, 16, 12, 0, 2 * Math.PI); g.fill(); g.stroke();
    this.changePoints = new THREE.Points(cpGeom, new THREE.PointsMaterial({
      size: CP_SIZE_PX, sizeAttenuation: false, map: new THREE.CanvasTexture(dot),
      transparent: true, alphaTest: 0.3, depthWrite: false }));
    this.changePoints.frustumCulled = false;
    this.changePointCount = 0;
    this.world.add(this.changePoints);

    this.overview = new THREE.PerspectiveCamera(50, 4 / 3, 0.1, 600);
    this.overviewOn = false;
    this.clearance = null;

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

  get viewName() { return this.overviewOn ? "overview" : VIEWS[this.viewIndex]; }

  cycleView() {
    this.viewIndex = (this.viewIndex + 1) % VIEWS.length;
    return this.viewName;
  }

  /** The map on, or back to the view before it. */
  toggleMap() {
    const map = VIEWS.indexOf("map");
    if (this.viewIndex === map) this.viewIndex = this._beforeMap ?? 0;
    else { this._beforeMap = this.viewIndex; this.viewIndex = map; }
    return this.viewName;
  }

  /** The briefing's view: the scene's first object and the drone, both in frame. */
  setOverview(on) { this.overviewOn = Boolean(on); }

  build(hello) {
    for (const c of [...this.sceneGroup.children]) { this.sceneGroup.remove(c); disposeTree(c); }
    this.colors = hello.colors;
    this.primitives = hello.scene.primitives;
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
    this.changePointCount = 0;
    this.changePoints.geometry.setDrawRange(0, 0);
  }

  addChangePoint(p) {
    const a = this.changePoints.geometry.attributes.position;
    if (this.changePointCount >= CP_MAX) { // drop the oldest half
      a.array.copyWithin(0, (CP_MAX / 2) * 3);
      this.changePointCount = CP_MAX / 2;
    }
    a.array.set(p, this.changePointCount * 3);
    this.changePointCount++;
    a.needsUpdate = true;
    this.changePoints.geometry.setDrawRange(0, this.changePointCount);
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
    this.clearance = s.clearance_m;
    for (const cp of s.change_points) this.addChangePoint(cp);
  }

  setSuggestion(msg) {
    for (const o of [this.icon, this.preview]) if (o) { o.parent.remove(o); disposeTree(o); }
    this.icon = this.preview = null;
    if (!msg || !msg.active) return;
    const color = this.colors[msg.shape] || "#ffffff";
    if (msg.preview.length >= 2) {
      // one tube, drawn twice: solid where visible, faint through whatever hides it
      this.preview = tube(msg.preview.map(enu), 0.04, color);
      const hidden = new THREE.Mesh(this.preview.geometry, new THREE.MeshBasicMaterial({
        color, transparent: true, opacity: 0.35, depthTest: false, depthWrite: false }));
      hidden.renderOrder = 5;
      this.preview.add(hidden);
      const pts = msg.preview;
      const arc = [0];
      for (let i = 1; i < pts.length; i++) {
        arc.push(arc[i - 1] + Math.hypot(pts[i][0] - pts[i - 1][0], pts[i][1] - pts[i - 1][1],
                                         pts[i][2] - pts[i - 1][2]));
      }
      this.previewPath = { pts, arc, segments: this.preview.geometry.parameters.tubularSegments };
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
    helix.material.depthTest = false; // over the obstacle it is about
    helix.renderOrder = 20;
    helix.position.z = -0.5;
    const arrow = new THREE.Mesh(new THREE.ConeGeometry(0.09, 0.25, 12),
      new THREE.MeshBasicMaterial({ color, depthTest: false }));
    arrow.renderOrder = 20;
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
    if (this.renderer.xr.isPresenting) return this.fpv;
    if (this.overviewOn) return this.overview;
    if (this.viewName === "FPV") return this.fpv;
    return this.viewName === "chase" ? this.chase : this.map;
  }

  /** Show the preview from PREVIEW_LEAD_M along it past the point nearest the drone. */
  _trimPreview(e) {
    const pp = this.previewPath;
    if (!this.preview || !pp) return;
    let best = 0;
    let bestD = Infinity;
    for (let i = 0; i < pp.pts.length; i++) {
      const q = pp.pts[i];
      const d = (q[0] - e.x) ** 2 + (q[1] - e.y) ** 2 + (q[2] - e.z) ** 2;
      if (d < bestD) { bestD = d; best = i; }
    }
    const total = pp.arc[pp.arc.length - 1] || 1;
    const from = Math.min(pp.segments, Math.ceil(((pp.arc[best] + PREVIEW_LEAD_M) / total) * pp.segments));
    this.preview.geometry.setDrawRange(from * RADIAL * 6, (pp.segments - from) * RADIAL * 6);
  }

  /** Frame the first object of the scene and the drone from beyond the drone. */
  _placeOverview() {
    const prim = this.primitives && this.primitives[0];
    const e = this.rig.position;
    const toThree = (x, y, z) => new THREE.Vector3(x, z, -y);
    if (!prim) { this.overview.position.copy(toThree(e.x, e.y - 8, e.z + 4)); this.overview.lookAt(toThree(e.x, e.y, e.z)); return; }
    const R = prim.pose.rotation;
    const h = prim.height ?? prim.size_z ?? 2;
    const width = 2 * (prim.radius ?? prim.base_radius ?? Math.max(prim.size_x ?? 1, prim.size_y ?? 1) / 2);
    const base = prim.pose.position;
    const c = [base[0] + (R[0][2] * h) / 2, base[1] + (R[1][2] * h) / 2, base[2] + (R[2][2] * h) / 2];
    let ux = e.x - c[0];
    let uy = e.y - c[1];
    const away = Math.hypot(ux, uy) || 1;
    ux /= away; uy /= away;
    const half = THREE.MathUtils.degToRad(this.overview.fov / 2);
    const dist = Math.max(away + 4, (0.75 * Math.max(h, width)) / Math.tan(half) + width / 2);
    this.overview.position.copy(toThree(c[0] + ux * dist, c[1] + uy * dist, c[2] + 0.35 * dist));
    this.overview.lookAt(toThree(c[0], c[1], c[2]));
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
    if (this.icon) { // ahead of the drone, up; nearer (and smaller: the same on screen) when
      // the obstacle is close, and drawn over it either way
      const e = this.rig.position;
      const d = Math.max(1.2, Math.min(3.5, this.clearance == null ? 3.5 : 0.6 * this.clearance));
      this.icon.position.set(e.x + d * Math.cos(yaw), e.y + d * Math.sin(yaw), e.z + 0.2 * d);
      this.icon.scale.setScalar(0.8 * (d / 3.5));
      this.icon.rotation.z = yaw;
      this.iconSpin.rotation.z = this.iconHeading - yaw;
    }
    this._trimPreview(this.rig.position);
    if (this.overviewOn) this._placeOverview();
    const cam = this.activeCamera();
    this.drone.visible = cam !== this.fpv;
    this.renderer.render(this.scene, cam);
    this.frames++;
  }
}
