/**
 * WebXR: the Enter VR button (immersive-vr, local-floor), controller rays, and
 * headset controls:
 *   left thumbstick   move on the floor, in the direction you look
 *   right thumbstick  turn (smooth, left/right)
 *   A / X button      enhancement on/off
 *   B / Y button      cycle the point size (x0.5, x0.75, x1, x1.5, x2)
 * and a stats panel (FPS, frame ms, points) floating at the left of the view.
 * Rays are plain lines (nothing fetched: no controller model download).
 */
import type { Messages } from '../ui/Messages';
import type { Viewer } from '../viewer/Viewer';
import { XRControls } from './XRControls';

export function setupXR(viewer: Viewer, messages: Messages): HTMLButtonElement {
  const button = document.createElement('button');
  button.id = 'enter-vr';
  button.type = 'button';
  button.textContent = 'ENTER VR';
  Object.assign(button.style, {
    position: 'fixed', bottom: '16px', right: '16px', padding: '10px 16px', border: '1px solid #fff',
    borderRadius: '4px', background: '#000c', color: '#fff', font: 'bold 13px sans-serif', zIndex: '10',
    cursor: 'pointer',
  });
  document.body.appendChild(button);
  const xr = navigator.xr;
  if (!xr) {
    button.textContent = 'VR NOT AVAILABLE';
    button.disabled = true;
  } else {
    xr.isSessionSupported('immersive-vr').then((ok) => {
      if (!ok) { button.textContent = 'VR NOT SUPPORTED'; button.disabled = true; }
    }).catch(() => { button.disabled = true; });
  }
  let session: XRSession | null = null;
  button.onclick = async () => {
    if (session) { await session.end(); return; }
    try {
      session = await (navigator.xr as XRSystem).requestSession('immersive-vr', { requiredFeatures: ['local-floor'] });
      session.addEventListener('end', () => { session = null; button.textContent = 'ENTER VR'; });
      await viewer.renderer.xr.setSession(session);
      button.textContent = 'EXIT VR';
    } catch (err) {
      session = null;
      messages.error(`cannot enter VR: ${(err as Error).message}`);
    }
  };
  new XRControls(viewer);
  return button;
}
