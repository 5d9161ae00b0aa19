/**
 * Viewer entry point. URL parameters:
 *   ?count=N            stress scene: N people (static and dynamic) on a grid
 *   ?xr-emulator=quest3 emulate a Meta Quest 3 with iwer (a real immersive-vr session, no headset)
 *   ?mode=points        vanilla THREE.Points (?mode=instanced: splats on instanced quads)
 *   ?shadows=0          start with blob shadows off
 *   ?size=WxH           fixed canvas size (tests, benchmarks)
 *   ?scene=URL          load this scene JSON instead of scene.json; ?scene=none loads nothing
 *   ?gui=0              no lil-gui panel
 *   ?glb-points=N       points sampled on each skinned GLB human (default 20000)
 *   ?calibrate=1        judged size calibration (src/calibrate): adjust, confirm, save SplatParams
 *                       (also the GUI's "calibrate size" button)
 */
import { TestApi } from './api/TestApi';
import { SceneLoader, type SceneJson } from './scene/SceneLoader';
import { Messages } from './ui/Messages';
import { Progress } from './ui/Progress';
import { StatsOverlay } from './ui/StatsOverlay';
import { Viewer } from './viewer/Viewer';
import { ModelManager } from './model/ModelManager';

declare global {
  interface Window { pointlift: TestApi }
}

async function main() {
  const q = new URLSearchParams(location.search);
  const emulator = q.get('xr-emulator');
  if (emulator) {
    const { installEmulator } = await import('./xr/emulator');
    await installEmulator(emulator);
  }
  const size = q.get('size')?.match(/^(\d+)x(\d+)$/);
  const viewer = new Viewer(document.getElementById('app') as HTMLElement,
    size ? { width: +size[1], height: +size[2], pixelRatio: 1 } : {});
  const messages = new Messages();
  const progress = new Progress();
  const loader = new SceneLoader(viewer, messages, progress);
  loader.glbPoints = Number(q.get('glb-points')) || loader.glbPoints;
  const api = new TestApi(viewer, loader, messages);
  window.pointlift = api;
  const mode = q.get('mode');
  if (mode === 'points' || mode === 'instanced') viewer.setMode(mode);
  if (q.get('shadows') === '0') viewer.setShadows(false);
  new StatsOverlay(viewer, document.getElementById('stats'));
  const models = new ModelManager(viewer, messages);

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
  if (scene.model) await models.loadUrl(scene.model);
  await loader.load(scene, { count });
  frameScene(viewer);
  let gui: { refresh(): void } | null = null;
  // one calibration at a time: opening it again starts it over
  let stopCalibration: (() => void) | null = null;
  const calibrate = async () => {
    const { startCalibration } = await import('./calibrate/viewerHost');
    stopCalibration?.();
    const { calibration, stop } = startCalibration(viewer);
    const off = calibration.onChange(() => { if (calibration.state === 'done') gui?.refresh(); });
    stopCalibration = () => { off(); stop(); };
    api.calibration = calibration;
    calibration.start();
  };
  if (q.get('gui') !== '0') {
    const { Gui } = await import('./ui/Gui');
    gui = new Gui(viewer, loader, models, messages, () => void calibrate());
  }
  const { SequencePlayer } = await import('./ui/SequencePlayer');
  new SequencePlayer(loader);
  if (q.get('calibrate')) await calibrate();
  api._setReady();
}

/** Put the camera 2.5 m in front of the first person, looking at its centre. */
function frameScene(viewer: Viewer) {
  const first = viewer.people[0];
  if (!first) return;
  const b = first.bounds();
  const c = first.object.position;
  const target: [number, number, number] = [b.center[0] + c.x, b.center[1] + c.y, b.center[2] + c.z];
  const height = b.max[1] - b.min[1];
  const dist = Math.max(1.5, 1.4 * height / (2 * Math.tan((25 * Math.PI) / 180)));
  viewer.setCamera({ eye: [target[0], target[1] + 0.1, target[2] + dist], target });
}

main().catch((err) => {
  console.error(err);
  const box = document.getElementById('messages');
  if (box) box.innerHTML = `<div class="msg">viewer failed to start: ${String(err?.message ?? err)}</div>`;
});
