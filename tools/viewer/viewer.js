// The flood viewer (tools/viewer/index.html): the model opaque, the water translucent, an orbit
// camera, play/pause and a frame slider over the frames of frames.js, which sets
// `window.floodsphManifest = {"fps": F, "frames": [{"file": "frame_000000.glb", "script":
// "frame_000000.glb.js", "frame": 0, "time": 0.0}, ...]}`. Served over HTTP the page fetches each
// .glb; opened from disk (file://), where browsers refuse fetch and ES modules but not classic
// scripts, each frame arrives as a script calling `floodsphFrame(script, base64)`. build.py bundles this file and three.js
// into viewer.bundle.js (esbuild). Frames load on demand and stay cached. `window.viewer` is
// the hook the browser test drives: `await viewer.show(k)` renders frame index k and resolves
// once it is on screen.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

async function main() {
  const manifest = window.floodsphManifest;
  const frames = manifest.frames;
  const container = document.getElementById('view');
  // `?quality=high`: antialiasing and the files' PBR materials. The default draws with Lambert
  // shading and no antialiasing, which a machine without a GPU (software WebGL) can keep up with.
  const high = new URLSearchParams(location.search).get('quality') === 'high';
  const renderer = new THREE.WebGLRenderer({ antialias: high, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio);
  renderer.setSize(window.innerWidth, window.innerHeight);
  container.appendChild(renderer.domElement);

  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xe8e8e4);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x8a8a80, 2.0));
  const sun = new THREE.DirectionalLight(0xffffff, 1.5);
  sun.position.set(1, 2, 1.5);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(45, window.innerWidth / window.innerHeight, 0.01, 1e5);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.addEventListener('change', render);

  const loader = new GLTFLoader();
  const cache = new Map();
  let model = null;
  let water = null;
  let current = -1;

  // Script name -> the resolve of its pending load.
  const pending = new Map();
  window.floodsphFrame = (script, base64) => {
    const text = atob(base64);
    const bytes = new Uint8Array(text.length);
    for (let k = 0; k < text.length; k++) bytes[k] = text.charCodeAt(k);
    pending.get(script)(bytes.buffer);
    pending.delete(script);
  };

  const fromDisk = location.protocol === 'file:';

  function load(index) {
    if (!cache.has(index) && !fromDisk) {
      cache.set(index, loader.loadAsync(frames[index].file));
    }
    if (!cache.has(index)) {
      const script = frames[index].script;
      const buffer = new Promise((resolve, reject) => {
        pending.set(script, resolve);
        const tag = document.createElement('script');
        tag.src = script;
        tag.onerror = () => reject(new Error(`cannot load ${script}`));
        tag.onload = () => tag.remove();
        document.head.appendChild(tag);
      });
      cache.set(index, buffer.then((b) => loader.parseAsync(b, '')));
    }
    return cache.get(index);
  }

  function render() {
    renderer.render(scene, camera);
  }

  // The file's material as a Lambert one of the same colour and opacity (unless `high`).
  function simplified(node) {
    if (high || !node || node.userData.simplified) return node;
    node.userData.simplified = true;
    const m = node.material;
    node.material = new THREE.MeshLambertMaterial({
      color: m.color, opacity: m.opacity, transparent: m.transparent, side: m.side,
    });
    return node;
  }

  function frame(gltf) {
    const waterNode = gltf.scene.getObjectByName('water');
    const modelNode = gltf.scene.getObjectByName('model');
    return { water: simplified(waterNode) || null, model: simplified(modelNode) || null };
  }

  async function show(index) {
    const gltf = await load(index);
    const parts = frame(gltf);
    if (!model && parts.model) {
      model = parts.model.clone();
      scene.add(model);
      const box = new THREE.Box3().setFromObject(model);
      const centre = box.getCenter(new THREE.Vector3());
      const size = box.getSize(new THREE.Vector3()).length();
      camera.position.copy(centre).add(new THREE.Vector3(0.6, 0.5, 0.8).multiplyScalar(size));
      camera.near = size / 1000;
      camera.far = size * 10;
      camera.updateProjectionMatrix();
      controls.target.copy(centre);
      controls.update();
    }
    if (water) scene.remove(water);
    water = parts.water ? parts.water.clone() : null;
    if (water) {
      water.material.depthWrite = false;
      water.renderOrder = 1;
      scene.add(water);
    }
    current = index;
    slider.value = String(index);
    timeLabel.textContent = `t = ${frames[index].time.toFixed(2)} s`;
    frameLabel.textContent = `frame ${frames[index].frame} (${index + 1}/${frames.length})`;
    render();
    return waterBox();
  }

  // The water's bounding box on screen, in CSS pixels (null without water): for the test.
  function waterBox() {
    if (!water) return null;
    const box = new THREE.Box3().setFromObject(water);
    let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
    for (const cx of [box.min.x, box.max.x]) for (const cy of [box.min.y, box.max.y]) for (const cz of [box.min.z, box.max.z]) {
      const p = new THREE.Vector3(cx, cy, cz).project(camera);
      const sx = (p.x + 1) / 2 * window.innerWidth;
      const sy = (1 - p.y) / 2 * window.innerHeight;
      x0 = Math.min(x0, sx); x1 = Math.max(x1, sx); y0 = Math.min(y0, sy); y1 = Math.max(y1, sy);
    }
    return { x0, y0, x1, y1 };
  }

  const slider = document.getElementById('slider');
  const timeLabel = document.getElementById('time');
  const frameLabel = document.getElementById('frame');
  const playButton = document.getElementById('play');
  slider.max = String(frames.length - 1);
  slider.addEventListener('input', () => show(Number(slider.value)));

  let playing = false;
  let shown = 0;
  async function play() {
    const interval = 1000 / (manifest.fps || 10);
    while (playing) {
      const started = performance.now();
      await show((current + 1) % frames.length);
      shown += 1;
      const wait = interval - (performance.now() - started);
      if (wait > 0) await new Promise((r) => setTimeout(r, wait));
    }
  }
  playButton.addEventListener('click', () => {
    playing = !playing;
    playButton.textContent = playing ? 'pause' : 'play';
    if (playing) play();
  });

  window.addEventListener('resize', () => {
    camera.aspect = window.innerWidth / window.innerHeight;
    camera.updateProjectionMatrix();
    renderer.setSize(window.innerWidth, window.innerHeight);
    render();
  });

  window.viewer = {
    frameCount: frames.length,
    show,
    // Frames per second of two passes over every frame as fast as possible: the first loads
    // and parses each file (unless the background preload got there first), the second draws
    // cached frames only.
    async benchmark() {
      const rates = [];
      for (let pass = 0; pass < 2; pass++) {
        const started = performance.now();
        for (let k = 0; k < frames.length; k++) {
          await show(k);
          // Rendering is asynchronous: reading a pixel waits until the frame is drawn.
          const gl = renderer.getContext();
          gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4));
        }
        rates.push(frames.length / ((performance.now() - started) / 1000));
      }
      return rates;
    },
    hideWater() { if (water) scene.remove(water); water = null; render(); },
  };
  await show(0);
  window.viewer.ready = true;
  // Load the other frames in the background, in order, so that playing does not wait on files.
  (async () => {
    for (let k = 1; k < frames.length; k++) await load(k);
  })();
}

main();
