// What the robot perceived, drawn with as few draw calls as there are kinds of
// mark: every detection's box in one set of lines, every cluster's points in one
// cloud, every label in one mesh of quads facing the camera, on one texture. With
// WebGL rendered in software a draw call costs more than the few hundred vertices it
// draws, so 18 detections (the clutter scene after a find) take 3 calls, not 54.

import * as THREE from "three";

export type Mark = {
  name: string; size: number[]; position: number[]; yaw: number;
  /** some of the cluster's points, in the world */
  points?: number[][];
};

// the 12 edges of a box, as pairs of its corners (corner k has x, y, z signs from bits 0, 1, 2)
const EDGES = [[0, 1], [2, 3], [4, 5], [6, 7], [0, 2], [1, 3], [4, 6], [5, 7], [0, 4], [1, 5], [2, 6], [3, 7]];

/** Every detection's box outlined, in its colour: one LineSegments whose
 *  ``userData.names`` lists the boxes in the order drawn (24 vertices each). */
export function boxesOf(items: Mark[], colours: THREE.Color[]): THREE.LineSegments {
  const position = new Float32Array(items.length * 24 * 3);
  const colour = new Float32Array(items.length * 24 * 3);
  items.forEach((d, i) => {
    const c = Math.cos(d.yaw);
    const s = Math.sin(d.yaw);
    const corner = (k: number): number[] => {
      const x = (k & 1 ? 0.5 : -0.5) * d.size[0];
      const y = (k & 2 ? 0.5 : -0.5) * d.size[1];
      const z = (k & 4 ? 0.5 : -0.5) * d.size[2];
      return [d.position[0] + c * x - s * y, d.position[1] + s * x + c * y, d.position[2] + z];
    };
    EDGES.flat().forEach((k, j) => {
      position.set(corner(k), (i * 24 + j) * 3);
      colour.set([colours[i].r, colours[i].g, colours[i].b], (i * 24 + j) * 3);
    });
  });
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(position, 3));
  geometry.setAttribute("color", new THREE.BufferAttribute(colour, 3));
  const lines = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ vertexColors: true }));
  lines.name = "perceived-boxes";
  lines.userData = { names: items.map((d) => d.name) };
  return lines;
}

/** Every cluster's points, in its detection's colour: one Points whose
 *  ``userData.ranges`` gives each detection's first point and count. */
export function pointsOf(items: Mark[], colours: THREE.Color[]): THREE.Points {
  const total = items.reduce((n, d) => n + (d.points?.length ?? 0), 0);
  const position = new Float32Array(total * 3);
  const colour = new Float32Array(total * 3);
  const ranges: Record<string, [number, number]> = {};
  let at = 0;
  items.forEach((d, i) => {
    const points = d.points ?? [];
    ranges[d.name] = [at, points.length];
    for (const q of points) {
      position.set([q[0], q[1], q[2]], at * 3);
      colour.set([colours[i].r, colours[i].g, colours[i].b], at * 3);
      at++;
    }
  });
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(position, 3));
  geometry.setAttribute("color", new THREE.BufferAttribute(colour, 3));
  const cloud = new THREE.Points(geometry, new THREE.PointsMaterial({ vertexColors: true, size: 3, sizeAttenuation: false }));
  cloud.name = "perceived-points";
  cloud.userData = { ranges };
  return cloud;
}

const LABEL_W = 256; // pixels of a label on the texture
const LABEL_H = 48;
const LABEL_SIZE = [0.24, 0.045]; // metres a label spans, as seen from where it is

// three.js's sprite in a few lines: each quad's corners are moved in the camera's
// frame, so it faces the camera and shrinks with distance; the texture's colours are
// the canvas's own (sRGB in, sRGB out)
const LABEL_VERTEX = `
attribute vec2 corner;
uniform vec2 size;
varying vec2 vUv;
void main() {
  vUv = uv;
  vec4 at = modelViewMatrix * vec4(position, 1.0);
  at.xy += corner * size;
  gl_Position = projectionMatrix * at;
}`;
const LABEL_FRAGMENT = `
uniform sampler2D atlas;
varying vec2 vUv;
void main() {
  gl_FragColor = texture2D(atlas, vUv);
}`;

/** Labels at points (the world's frame), each text in its colour on a pale ground:
 *  one mesh on one texture with a row per label, drawn over everything; its
 *  ``userData.labels`` lists the texts in order. */
export function labelsOf(texts: string[], at: THREE.Vector3[], colours: THREE.Color[]): THREE.Mesh {
  const canvas = document.createElement("canvas");
  canvas.width = LABEL_W;
  canvas.height = LABEL_H * texts.length;
  const g = canvas.getContext("2d")!;
  g.font = "26px sans-serif";
  texts.forEach((text, i) => {
    g.fillStyle = "rgba(255,255,255,0.85)";
    g.fillRect(0, i * LABEL_H, LABEL_W, LABEL_H);
    g.fillStyle = `#${colours[i].getHexString()}`;
    g.fillText(text, 8, i * LABEL_H + 33);
  });
  const n = texts.length;
  const position = new Float32Array(n * 4 * 3);
  const corner = new Float32Array(n * 4 * 2);
  const uv = new Float32Array(n * 4 * 2);
  const index: number[] = [];
  for (let i = 0; i < n; i++) {
    const top = 1 - i / n; // the texture's rows, top first (flipped as drawn)
    const bottom = 1 - (i + 1) / n;
    [[-0.5, -0.5, 0, bottom], [0.5, -0.5, 1, bottom], [0.5, 0.5, 1, top], [-0.5, 0.5, 0, top]].forEach(([cx, cy, u, v], k) => {
      position.set([at[i].x, at[i].y, at[i].z], (i * 4 + k) * 3);
      corner.set([cx, cy], (i * 4 + k) * 2);
      uv.set([u, v], (i * 4 + k) * 2);
    });
    index.push(i * 4, i * 4 + 1, i * 4 + 2, i * 4, i * 4 + 2, i * 4 + 3);
  }
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(position, 3));
  geometry.setAttribute("corner", new THREE.BufferAttribute(corner, 2));
  geometry.setAttribute("uv", new THREE.BufferAttribute(uv, 2));
  geometry.setIndex(index);
  const material = new THREE.ShaderMaterial({
    uniforms: { atlas: { value: new THREE.CanvasTexture(canvas) }, size: { value: new THREE.Vector2(...LABEL_SIZE) } },
    vertexShader: LABEL_VERTEX, fragmentShader: LABEL_FRAGMENT,
    transparent: true, depthTest: false, depthWrite: false,
  });
  const mesh = new THREE.Mesh(geometry, material);
  mesh.name = "perceived-labels";
  mesh.frustumCulled = false; // its bounds are the labels' centres, not their quads
  mesh.renderOrder = 1;
  mesh.userData = { labels: texts };
  return mesh;
}
