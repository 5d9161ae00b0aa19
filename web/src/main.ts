/**
 * Viewer entry point. URL parameters:
 *   ?count=N            stress scene: N people (static and dynamic) on a grid
 *   ?xr-emulator=quest3 emulate a Meta Quest 3 with iwer (a real immersive-vr session, no headset)
 *   ?mode=points        vanilla THREE.Points (?mode=instanced: splats on instanced patches)
 *   ?shadows=0          start with blob shadows off
 *   ?size=WxH           fixed canvas size (tests, benchmarks)
 *   ?scene=URL          load this scene JSON instead of scene.json; ?scene=none loads nothing
 *   ?gui=0              no lil-gui panel
 *   ?glb-points=N       points sampled on each skinned GLB human (default: the loaded model's
 *                       pointlift.input_points {"points": n}, or the geometric middle of its
 *                       {"range": [lo, hi]}, else 20000)
 *   ?up=auto|+y|-y|+z|-z|+x|-x   the files' up axis (default: scene.json's `up`, else auto)
 *   ?units=auto|m|cm|mm the files' units (default: scene.json's `units`, else auto)
 *   ?calibrate=1        judged size calibration (src/calibrate): adjust, confirm, save SplatParams
 *                       (also the GUI's "calibrate size" button)
 */
import { TestApi } from './api/TestApi';
import { parseUnits, parseUp } from './io/normalise';
import { DropZone } from './ui/DropZone';
import { frameView } from './viewer/framing';
import { SceneLoader, type SceneJson } from './scene/SceneLoader';
import { Messages } from './ui/Messages';
import { Progress } from './ui/Progress';
import { StatsOverlay } from './ui/StatsOverlay';
import { Viewer } from './viewer/Viewer';
import { ModelManager } from './model/ModelManager';
import { trainedPoints } from './model/metadata';

declare global {
  interface Window {
    pointlift: TestApi;
  }
}

async function main() {
  const q = new URLSearchParams(location.search);
  const emulator = q.get('xr-emulator');
  if (emulator) {
    const { installEmulator } = await import('./xr/emulator');
    await installEmulator(emulator);
  }
  const size = q.get('size')?.match(/^(\d+)x(\d+)$/);
  const viewer = new Viewer(
    document.getElementById('app') as HTMLElement,
    size ? { width: +size[1], height: +size[2], pixelRatio: 1 } : {},
  );
  const messages = new Messages();
  const progress = new Progress();
  const loader = new SceneLoader(viewer, messages, progress);
  const glbPoints = Number(q.get('glb-points')) || 0;
  loader.glbPoints = glbPoints || loader.glbPoints;
  const api = new TestApi(viewer, loader, messages);
  window.pointlift = api;
  const mode = q.get('mode');
  if (mode === 'points' || mode === 'instanced') viewer.setMode(mode);
  if (q.get('shadows') === '0') viewer.setShadows(false);
  new StatsOverlay(viewer, document.getElementById('stats'));
  const models = new ModelManager(viewer, messages);
  // GLB humans are sampled at the density the network was trained on (unless ?glb-points= says)
  models.listeners.add(() => {
    const n = trainedPoints(models.meta?.input_points);
    if (glbPoints || !Number.isInteger(n) || n <= 0 || n === loader.glbPoints) return;
    loader.glbPoints = n;
    // a network loaded after the GLB humans: sample them again at its density
    if (viewer.people.some((p) => p.kind === 'skinned')) void loader.reload();
  });
  api.drop = new DropZone(loader, models, messages);

  const { setupXR } = await import('./xr/XRSession');
  setupXR(viewer, messages);

  const count = Number(q.get('count') || 0) || undefined;
  const sceneUrl = q.get('scene') ?? 'scene.json';
  let scene: SceneJson = { assets: [] };
  if (sceneUrl !== 'none') {
    try {
      const res = await fetch(sceneUrl);
      if (!res.ok) throw new Error(`HTTP ${res.status}`);
      scene = await res.json();
    } catch (err) {
      messages.info(`no scene (${sceneUrl}: ${(err as Error).message}); showing a synthetic person`);
    }
    if (!scene.assets?.length) {
      scene = { ...scene, assets: [{ name: 'synthetic person', kind: 'synthetic', points: 50000 }] };
    }
  }
  // the URL overrides scene.json (`pointlift view --up`); a bad value is a message, auto is kept
  const choose = (key: 'up' | 'units') => {
    const v = q.get(key) ?? scene[key];
    if (!v) return;
    try {
      if (key === 'up') loader.up = parseUp(v);
      else loader.units = parseUnits(v);
    } catch (err) {
      messages.error((err as Error).message);
    }
  };
  choose('up');
  choose('units');
  if (scene.model) await models.loadUrl(scene.model);
  await loader.load(scene, { count });
  let gui: { refresh(): void } | null = null;
  // one calibration at a time: opening it again starts it over
  let stopCalibration: (() => void) | null = null;
  const calibrate = async () => {
    const { startCalibration } = await import('./calibrate/viewerHost');
    stopCalibration?.();
    const { calibration, stop } = startCalibration(viewer);
    const off = calibration.onChange(() => {
      if (calibration.state === 'done') gui?.refresh();
    });
    stopCalibration = () => {
      off();
      stop();
    };
    api.calibration = calibration;
    calibration.start();
  };
  if (q.get('gui') !== '0') {
    const { Gui } = await import('./ui/Gui');
    gui = new Gui(viewer, loader, models, messages, () => void calibrate());
  }
  // after the panel exists: the framing keeps people clear of it
  frameView(viewer);
  loader.loaded.add(() => frameView(viewer));
  const { SequencePlayer } = await import('./ui/SequencePlayer');
  new SequencePlayer(loader);
  if (q.get('calibrate')) await calibrate();
  api._setReady();
}

main().catch((err) => {
  console.error(err);
  const box = document.getElementById('messages');
  if (box) box.innerHTML = `<div class="msg">viewer failed to start: ${String(err?.message ?? err)}</div>`;
});
