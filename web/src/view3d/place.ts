// The 3D view of a simulated place, in plain three.js (no React): the PR2 from the
// simulator's own URDF and meshes (urdf-loader), the scene's bodies from their
// shapes, moved by the frames the session streams; a translucent ghost robot that
// plays a preview's trajectory; what the robot perceived (perceived.ts); and
// picking a body with the pointer. Everything is put in a group turned so that
// the simulator's z-up world stands in three.js's y-up one.

import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import { STLLoader } from "three/examples/jsm/loaders/STLLoader.js";
import { mergeGeometries } from "three/examples/jsm/utils/BufferGeometryUtils.js";
import URDFLoader, { type URDFJoint, type URDFRobot } from "urdf-loader";
import { boxesOf, labelsOf, type Mark, pointsOf } from "./perceived";

export type Visual = {
  body: number; link: number; name: string | null; role: string;
  geometry: "box" | "sphere" | "cylinder" | "capsule" | "cup";
  size: number[]; color: number[]; local: number[];
};
export type PoseFrame = { t: number; joints: number[]; links: Record<string, number[]>; repeat?: boolean };
export type Scene3D = {
  joints: string[]; floor: number[]; visuals: Visual[]; poses: Record<string, number[]>;
  moving: string[]; frame: PoseFrame;
};
export type Perceived = Mark & {
  role: string; landmark?: string; similarity?: number; lit?: boolean; found?: boolean;
};
export type ViewKind = "third" | "top" | "head";

const HEAD_FRAME = "high_def_optical_frame"; // the link the simulator's head camera is
const HEAD_FOV = 55; // vertical degrees, as the simulator's camera (perception.py)

function poseOf(o: THREE.Object3D, p: number[]) {
  o.position.set(p[0], p[1], p[2]);
  o.quaternion.set(p[3], p[4], p[5], p[6]);
}

function shape(v: Visual): THREE.BufferGeometry {
  const s = v.size;
  switch (v.geometry) {
    case "box":
      return new THREE.BoxGeometry(s[0], s[1], s[2]);
    case "sphere":
      return new THREE.SphereGeometry(s[0], 24, 16);
    case "cylinder":
      return new THREE.CylinderGeometry(s[1], s[1], s[0], 32).rotateX(Math.PI / 2);
    case "capsule":
      return new THREE.CapsuleGeometry(s[1], s[0], 8, 16).rotateX(Math.PI / 2);
    case "cup": // rim and bottom diameters, height; open at the top, centred
      return new THREE.CylinderGeometry(s[0] / 2, s[1] / 2, s[2], 32, 1, true).rotateX(Math.PI / 2);
  }
}

// grey, front faces only: with normals computed from the faces, drawing both sides
// changed at most 2 pixels of 96,571 in five views of the PR2, and took a fifth longer
const ROBOT_MATERIAL = new THREE.MeshLambertMaterial({ color: 0x8a939c });

/** Free what an object and those below it hold on the GPU: geometries, materials
 *  and their textures (the labels' is a uniform). */
function disposeAll(root: THREE.Object3D) {
  root.traverse((x) => {
    const m = x as THREE.Mesh;
    m.geometry?.dispose();
    const mats = Array.isArray(m.material) ? m.material : m.material ? [m.material] : [];
    for (const mat of mats) {
      (mat as THREE.MeshBasicMaterial).map?.dispose();
      for (const u of Object.values((mat as THREE.ShaderMaterial).uniforms ?? {})) {
        if (u.value instanceof THREE.Texture) u.value.dispose();
      }
      mat.dispose();
    }
  });
}

/** Make the robot's meshes one per part that moves: all the meshes below a moving
 *  joint, down to the next one, are fixed to each other, so they are merged into a
 *  mesh of that joint, drawn with one material. The PR2's 64 meshes become 22, and
 *  in software WebGL each draw call costs more than its few hundred triangles. */
function mergeRigid(robot: URDFRobot, material: THREE.Material) {
  robot.updateMatrixWorld(true);
  const meshes: THREE.Mesh[] = [];
  robot.traverse((o) => { if ((o as THREE.Mesh).isMesh) meshes.push(o as THREE.Mesh); });
  const parts = new Map<THREE.Object3D, THREE.BufferGeometry[]>();
  for (const m of meshes) {
    let anchor: THREE.Object3D = m.parent ?? robot;
    while (anchor !== robot && !((anchor as URDFJoint).isURDFJoint && (anchor as URDFJoint).jointType !== "fixed")) {
      anchor = anchor.parent ?? robot;
    }
    const geometry = new THREE.BufferGeometry();
    for (const name of ["position", "normal"]) geometry.setAttribute(name, m.geometry.getAttribute(name));
    geometry.setIndex(m.geometry.getIndex());
    const inAnchor = anchor.matrixWorld.clone().invert().multiply(m.matrixWorld);
    const part = parts.get(anchor) ?? [];
    part.push((geometry.index ? geometry.toNonIndexed() : geometry.clone()).applyMatrix4(inAnchor));
    parts.set(anchor, part);
    m.removeFromParent();
    m.geometry.dispose();
  }
  for (const [anchor, geometries] of parts) {
    const merged = mergeGeometries(geometries);
    geometries.forEach((g) => g.dispose());
    if (!merged) continue;
    const mesh = new THREE.Mesh(merged, material);
    mesh.name = `part:${anchor.name}`;
    anchor.add(mesh);
  }
}

export class PlaceView {
  readonly renderer: THREE.WebGLRenderer;
  readonly scene = new THREE.Scene();
  readonly world = new THREE.Group(); // z up
  readonly camera = new THREE.PerspectiveCamera(50, 1, 0.05, 60);
  readonly controls: OrbitControls;
  robot: URDFRobot | null = null;
  ghost: URDFRobot | null = null;
  joints: string[] = [];
  view: ViewKind = "third";
  /** frames drawn in the last whole second; the frames streamed that were applied,
   *  and of those the fresh ones (not a repeat of the last while the robot stood) */
  fps = 0;
  applied = 0;
  fresh = 0;
  /** frames drawn since the view was made, and the milliseconds their drawing took */
  drawn = 0;
  drawMs = 0;
  /** draw at every animation frame, not only when something changed (benchmarks) */
  continuous = false;
  private dirty = true;
  private links = new Map<string, THREE.Group>();
  private pickable: THREE.Object3D[] = [];
  private perceived = new THREE.Group();
  private frames = 0;
  private second = performance.now();
  private running = true;
  private ghostPlay: { frames: PoseFrame[]; joints: string[]; start: number } | null = null;
  private floor: THREE.Mesh | null = null;
  private sceneKey = "";

  constructor(readonly canvas: HTMLCanvasElement, private meshUrl: (path: string) => string) {
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: false });
    this.renderer.setPixelRatio(1);
    this.scene.background = new THREE.Color(0xe8ecef);
    this.world.rotation.x = -Math.PI / 2;
    this.scene.add(this.world);
    this.world.add(this.perceived);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 2.2));
    this.scene.add(new THREE.AmbientLight(0xffffff, 0.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(3, 6, 2);
    this.scene.add(sun);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.enableDamping = false;
    this.controls.addEventListener("change", () => this.invalidate());
    this.setView("third");
    this.loop();
  }

  /** Draw again at the next animation frame: the view draws only when something
   *  changed (a frame, the camera, a ghost playing), so an idle view costs nothing
   *  of a CPU that renders WebGL in software. */
  invalidate() {
    this.dirty = true;
  }

  /** The robot, from the server's URDF; its meshes through ``meshUrl``. */
  loadRobot(url: string): Promise<URDFRobot> {
    const manager = new THREE.LoadingManager();
    const loader = new URDFLoader(manager);
    const stl = new STLLoader(manager);
    loader.loadMeshCb = (path, _manager, material, done) => {
      // normals from the faces: some of the STL files carry none (zeros: drawn black)
      stl.load(this.meshUrl(path), (geometry) => {
        geometry.computeVertexNormals();
        done(new THREE.Mesh(geometry, material));
      },
        undefined, (err) => done(new THREE.Object3D(), err as Error));
    };
    return new Promise((resolve, reject) => {
      loader.load(url, (robot) => {
        manager.onLoad = () => {
          mergeRigid(robot, ROBOT_MATERIAL);
          this.robot = robot;
          this.world.add(robot);
          this.invalidate();
          this.ghost = this.makeGhost(robot);
          resolve(robot);
        };
      }, undefined, reject);
    });
  }

  private makeGhost(robot: URDFRobot): URDFRobot {
    const ghost = robot.clone() as URDFRobot;
    const glass = new THREE.MeshLambertMaterial({ color: 0x3d8bfd, transparent: true, opacity: 0.35, depthWrite: false });
    ghost.traverse((o) => {
      const m = o as THREE.Mesh;
      if (m.isMesh) m.material = glass;
    });
    ghost.visible = false;
    ghost.name = "ghost";
    this.world.add(ghost);
    return ghost;
  }

  /** The place's bodies, as the server describes them. The same bodies again (the
   *  model comes after each command) only move: nothing is built anew. A link's
   *  visuals of one colour are merged into one mesh (a table is a top and four legs:
   *  one draw call, not five). */
  setScene(model: Scene3D) {
    this.invalidate();
    this.joints = model.joints;
    const key = JSON.stringify([model.floor, model.visuals]);
    if (key !== this.sceneKey) {
      this.sceneKey = key;
      this.build(model);
    }
    for (const [link, pose] of Object.entries(model.poses)) {
      const g = this.links.get(link);
      if (g) poseOf(g, pose);
    }
    this.applyFrame(model.frame);
  }

  private build(model: Scene3D) {
    for (const g of this.links.values()) {
      this.world.remove(g);
      disposeAll(g);
    }
    this.links.clear();
    this.pickable = [];
    if (this.floor) {
      this.world.remove(this.floor);
      disposeAll(this.floor);
    }
    this.floor = new THREE.Mesh(new THREE.PlaneGeometry(model.floor[0], model.floor[1]),
      new THREE.MeshLambertMaterial({ color: 0xdcdcd6 }));
    this.world.add(this.floor);
    const parts = new Map<string, Visual[]>(); // by link and colour
    for (const v of model.visuals) {
      const part = `${v.body}:${v.link}|${v.color.join(",")}|${v.geometry === "cup"}`;
      parts.set(part, [...(parts.get(part) ?? []), v]);
    }
    for (const visuals of parts.values()) {
      const v = visuals[0];
      const key = `${v.body}:${v.link}`;
      let group = this.links.get(key);
      if (!group) {
        group = new THREE.Group();
        group.name = key;
        this.links.set(key, group);
        this.world.add(group);
      }
      const pieces = visuals.map((u) => {
        const g = shape(u);
        const at = new THREE.Object3D();
        poseOf(at, u.local);
        at.updateMatrix();
        return (g.index ? g.toNonIndexed() : g).applyMatrix4(at.matrix);
      });
      const geometry = pieces.length === 1 ? pieces[0] : mergeGeometries(pieces);
      if (pieces.length > 1) pieces.forEach((g) => g.dispose());
      if (!geometry) continue;
      const [r, g, b, a] = v.color;
      const material = new THREE.MeshLambertMaterial({ color: new THREE.Color(r, g, b), transparent: a < 1, opacity: a, side: v.geometry === "cup" ? THREE.DoubleSide : THREE.FrontSide });
      const mesh = new THREE.Mesh(geometry, material);
      mesh.userData = { body: v.body, name: v.name, role: v.role };
      group.add(mesh);
      if (v.name && (v.role === "object" || v.role === "container")) this.pickable.push(mesh);
    }
  }

  /** The robot's joints and the moving links where a frame has them. */
  applyFrame(frame: PoseFrame) {
    this.invalidate();
    this.applied++;
    if (!frame.repeat) this.fresh++;
    if (this.robot) this.setJoints(this.robot, this.joints, frame.joints);
    for (const [key, pose] of Object.entries(frame.links)) {
      const g = this.links.get(key);
      if (g) poseOf(g, pose);
    }
  }

  private setJoints(robot: URDFRobot, names: string[], values: number[]) {
    names.forEach((n, i) => {
      if (robot.joints[n]) robot.setJointValue(n, values[i]);
    });
  }

  /** Play a preview's trajectory on the ghost, over its simulated duration (at most
   *  4 s of wall time); the ghost stays at its end until ``hideGhost``. */
  playGhost(frames: PoseFrame[], joints: string[], basePath: number[][] = []) {
    if (!this.ghost || !frames.length) return;
    this.ghost.visible = true;
    this.setPath(basePath);
    this.ghostPlay = { frames, joints, start: performance.now() };
  }

  hideGhost() {
    this.invalidate();
    this.setPath([]);
    this.ghostPlay = null;
    if (this.ghost) this.ghost.visible = false;
  }

  private path: THREE.Line | null = null;

  /** The base's path of a preview, drawn on the floor (none when it stays). */
  private setPath(points: number[][]) {
    if (this.path) {
      this.world.remove(this.path);
      this.path.geometry.dispose();
      this.path = null;
    }
    if (points.length < 2) return;
    this.path = new THREE.Line(new THREE.BufferGeometry().setFromPoints(points.map((q) => new THREE.Vector3(q[0], q[1], 0.01))),
      new THREE.LineBasicMaterial({ color: 0x3d8bfd }));
    this.path.name = "ghost-path";
    this.world.add(this.path);
  }

  private stepGhost(now: number) {
    const play = this.ghostPlay;
    if (!play || !this.ghost) return;
    const t0 = play.frames[0].t;
    const span = Math.max(play.frames[play.frames.length - 1].t - t0, 1e-3);
    const speed = Math.max(1, span / 4);
    const t = t0 + ((now - play.start) / 1000) * speed;
    let i = play.frames.findIndex((f) => f.t >= t);
    if (i < 0) i = play.frames.length - 1;
    this.setJoints(this.ghost, play.joints, play.frames[i].joints);
    if (i === play.frames.length - 1) this.ghostPlay = null; // it stays at the end
  }

  /** What the robot perceived: a box per detection, outlined, some of its cluster's
   *  points, and a label; the matched ones and those a hovered criterion lets in
   *  marked by colour. All the boxes are one set of lines, all the points one cloud
   *  and all the labels one mesh on one texture, coloured per vertex: three draw
   *  calls however many objects were seen (18 detections were 54 in software WebGL,
   *  where each costs more than its few hundred vertices). */
  setPerceived(items: Perceived[]) {
    this.invalidate();
    this.clearPerceived();
    if (!items.length) return;
    const colours = items.map((d) => new THREE.Color(d.lit ? 0xffb000 : d.landmark ? 0x14a44d : d.found ? 0x3d8bfd : 0x222222));
    this.perceived.add(boxesOf(items, colours), pointsOf(items, colours),
      labelsOf(items.map((d) => d.landmark ? `${d.name} = ${d.landmark}${d.similarity !== undefined ? ` (${d.similarity.toFixed(2)})` : ""}` : d.name),
        items.map((d) => new THREE.Vector3(d.position[0], d.position[1], d.position[2] + d.size[2] / 2 + 0.05)), colours));
  }

  /** Take the perceived boxes, points, labels and relations away, and free what
   *  they held on the GPU. */
  private clearPerceived() {
    disposeAll(this.perceived);
    this.perceived.clear();
  }

  /** Arrows (on, in) and lines (near, and the rest) between perceived objects. */
  setRelations(links: { from: string; to: string; relation: string }[], items: Perceived[]) {
    this.invalidate();
    const at = new Map(items.map((d) => [d.name, new THREE.Vector3(...d.position)]));
    for (const l of links) {
      const a = at.get(l.from);
      const b = at.get(l.to);
      if (!a || !b) continue;
      if (l.relation === "on" || l.relation === "in") {
        const dir = b.clone().sub(a);
        const arrow = new THREE.ArrowHelper(dir.clone().normalize(), a, dir.length(), 0xffb000, 0.03, 0.02);
        arrow.name = `relation:${l.relation}:${l.from}:${l.to}`;
        this.perceived.add(arrow);
      } else {
        const line = new THREE.Line(new THREE.BufferGeometry().setFromPoints([a, b]), new THREE.LineBasicMaterial({ color: 0xffb000 }));
        line.name = `relation:${l.relation}:${l.from}:${l.to}`;
        this.perceived.add(line);
      }
    }
  }

  setView(kind: ViewKind) {
    this.invalidate();
    this.view = kind;
    this.controls.enabled = kind !== "head";
    const base = this.robot ? new THREE.Vector3().setFromMatrixPosition(this.robot.matrixWorld) : new THREE.Vector3();
    if (kind === "top") {
      this.camera.position.set(base.x + 0.8, 3.5, base.z + 0.01);
      this.controls.target.set(base.x + 0.8, 0, base.z);
    } else if (kind === "third") {
      this.camera.position.set(base.x - 2.2, 2.0, base.z + 2.2);
      this.controls.target.set(base.x + 0.6, 0.6, base.z - 0.2);
    }
    this.camera.fov = kind === "head" ? HEAD_FOV : 50;
    this.camera.updateProjectionMatrix();
    this.controls.update();
  }

  /** The head camera, placed where the simulator's is (its optical frame: z ahead,
   *  y down), with the simulator's field of view. */
  headCamera(aspect = 320 / 240): THREE.PerspectiveCamera | null {
    const frame = this.robot?.frames?.[HEAD_FRAME] ?? this.robot?.links?.[HEAD_FRAME];
    if (!frame) return null;
    frame.updateWorldMatrix(true, false);
    const cam = new THREE.PerspectiveCamera(HEAD_FOV, aspect, 0.05, 20);
    const m = frame.matrixWorld.clone().multiply(new THREE.Matrix4().makeRotationX(Math.PI)); // optical to three's -z ahead, y up
    m.decompose(cam.position, cam.quaternion, cam.scale);
    cam.updateMatrixWorld(true);
    return cam;
  }

  /** The body under a pointer position (client coordinates), with the point hit and
   *  where that point is in the head camera's image (pixels of 320 x 240). */
  pick(clientX: number, clientY: number): { name: string; role: string; u: number; v: number } | null {
    const hit = this.hitAt(clientX, clientY);
    const head = this.headCamera();
    if (!hit || !head) return null;
    const p = hit.point.clone().project(head);
    return { name: hit.object.userData.name, role: hit.object.userData.role, u: ((p.x + 1) / 2) * 320, v: ((1 - p.y) / 2) * 240 };
  }

  private caster(clientX: number, clientY: number): THREE.Raycaster {
    const r = this.canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - r.left) / r.width) * 2 - 1, -((clientY - r.top) / r.height) * 2 + 1);
    const caster = new THREE.Raycaster();
    caster.setFromCamera(ndc, this.camera);
    return caster;
  }

  /** The nearest object or container under a pointer position. */
  private hitAt(clientX: number, clientY: number): THREE.Intersection | undefined {
    return this.caster(clientX, clientY).intersectObjects(this.pickable, false)[0];
  }

  /** The ray under a pointer position, in the world's frame (z up). */
  private rayAt(clientX: number, clientY: number): THREE.Ray {
    this.world.updateMatrixWorld();
    return this.caster(clientX, clientY).ray.clone().applyMatrix4(this.world.matrixWorld.clone().invert());
  }

  private dragging: { name: string; group: THREE.Object3D; plane: THREE.Plane; grip: THREE.Vector3 } | null = null;

  /** Take hold of the object under the pointer, to move it by hand: its name, or
   *  null where there is none. It then slides on the level it stands at. */
  grab(clientX: number, clientY: number): string | null {
    const hit = this.hitAt(clientX, clientY);
    const group = hit?.object.parent;
    if (!hit || !group) return null;
    const plane = new THREE.Plane(new THREE.Vector3(0, 0, 1), -group.position.z);
    const at = this.rayAt(clientX, clientY).intersectPlane(plane, new THREE.Vector3());
    if (!at) return null;
    this.dragging = { name: hit.object.userData.name, group, plane, grip: group.position.clone().sub(at) };
    this.controls.enabled = false;
    return this.dragging.name;
  }

  /** Slide the held object under the pointer (drawn only: the simulator moves it
   *  when it is let go); where its centre would be, x and y. */
  drag(clientX: number, clientY: number): [number, number] | null {
    const d = this.dragging;
    if (!d) return null;
    const at = this.rayAt(clientX, clientY).intersectPlane(d.plane, new THREE.Vector3());
    if (!at) return null;
    d.group.position.set(at.x + d.grip.x, at.y + d.grip.y, d.group.position.z);
    this.invalidate();
    return [d.group.position.x, d.group.position.y];
  }

  /** Let go: the object's name and where it was put, or null if none was held. */
  drop(): { name: string; x: number; y: number } | null {
    const d = this.dragging;
    this.dragging = null;
    this.controls.enabled = this.view !== "head";
    return d ? { name: d.name, x: d.group.position.x, y: d.group.position.y } : null;
  }

  /** Where a body's centre is drawn on the canvas (client pixels), for tests and labels. */
  screenOf(name: string): { x: number; y: number } | null {
    const mesh = this.pickable.find((m) => m.userData.name === name);
    if (!mesh) return null;
    const p = new THREE.Vector3().setFromMatrixPosition(mesh.matrixWorld).project(this.camera);
    const r = this.canvas.getBoundingClientRect();
    return { x: r.left + ((p.x + 1) / 2) * r.width, y: r.top + ((1 - p.y) / 2) * r.height };
  }

  private resize() {
    const w = this.canvas.clientWidth;
    const h = this.canvas.clientHeight;
    if (w && h && (this.canvas.width !== w || this.canvas.height !== h)) {
      this.renderer.setSize(w, h, false);
      this.camera.aspect = w / h;
      this.camera.updateProjectionMatrix();
      this.dirty = true;
    }
  }

  private loop = () => {
    if (!this.running) return;
    requestAnimationFrame(this.loop);
    const now = performance.now();
    this.resize();
    if (this.ghostPlay) { this.stepGhost(now); this.dirty = true; }
    if (!this.dirty && !this.continuous) {
      if (now - this.second >= 1000) { this.fps = (this.frames * 1000) / (now - this.second); this.frames = 0; this.second = now; }
      return;
    }
    this.dirty = false;
    if (this.view === "head") {
      const head = this.headCamera(this.camera.aspect);
      if (head) {
        this.camera.position.copy(head.position);
        this.camera.quaternion.copy(head.quaternion);
      }
    } else {
      this.controls.update();
    }
    const t0 = performance.now();
    this.renderer.render(this.scene, this.camera);
    this.drawMs += performance.now() - t0;
    this.frames++;
    this.drawn++;
    if (now - this.second >= 1000) {
      this.fps = (this.frames * 1000) / (now - this.second);
      this.frames = 0;
      this.second = now;
    }
  };

  dispose() {
    this.running = false;
    this.controls.dispose();
    this.renderer.dispose();
  }
}
