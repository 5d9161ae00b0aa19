/** Gui: the lil-gui panel (people and their orientation, network, size law, lighting, enhancement, size calibration, stats). */
import GUI from 'lil-gui';
import { UNITS_CHOICES, UP_CHOICES } from '../io/normalise';
import type { ModelManager } from '../model/ModelManager';
import type { SceneLoader } from '../scene/SceneLoader';
import type { SplatParams } from '../splat/params';
import type { Messages } from './Messages';
import type { Viewer } from '../viewer/Viewer';

export class Gui {
  readonly gui = new GUI({ title: 'pointlift' });

  /** `calibrate` opens the judged size calibration (src/calibrate), as `?calibrate=1` does. */
  constructor(viewer: Viewer, loader: SceneLoader, models: ModelManager, messages: Messages, calibrate?: () => void) {
    const g = this.gui;
    const pick = (accept: string, then: (f: File) => void) => {
      const input = document.createElement('input');
      input.type = 'file';
      input.accept = accept;
      input.onchange = () => {
        if (input.files?.[0]) then(input.files[0]);
      };
      input.click();
    };

    const people = g.addFolder('People');
    const state = { count: viewer.people.length, mode: viewer.mode, shadows: viewer.shadows, url: '', stats: true };
    people
      .add(state, 'count', 1, 60, 1)
      .name('people')
      .onFinishChange((n: number) => {
        for (const p of [...viewer.people]) {
          viewer.peopleGroup.remove(p.object);
        }
        viewer.people.length = 0;
        loader.placeCrowd(n);
        for (const f of loader.loaded) f(); // frame the new crowd
      });
    people
      .add({ add: () => pick('.ply,.pcd,.glb,.gltf', (f) => void loader.addFile(f)) }, 'add')
      .name('add PLY/PCD/GLB file…');
    // the files' up axis and units: everything loaded is read and normalised again
    const orient = { up: loader.up === 'y' ? '+y' : loader.up === 'z' ? '+z' : loader.up, units: loader.units };
    const reorient = () => {
      loader.up = orient.up;
      loader.units = orient.units;
      void loader.reload();
    };
    people.add(orient, 'up', UP_CHOICES).name('up axis').onChange(reorient);
    people.add(orient, 'units', UNITS_CHOICES).name('units').onChange(reorient);
    people
      .add(state, 'mode', ['splat', 'instanced', 'points'])
      .name('draw')
      .onChange((m: 'splat' | 'instanced' | 'points') => viewer.setMode(m));
    people
      .add(state, 'shadows')
      .name('blob shadows')
      .onChange((v: boolean) => viewer.setShadows(v));

    const net = g.addFolder('Network');
    const netState = { model: models.name || '(none)' };
    const label = net.add(netState, 'model').disable();
    models.listeners.add(() => {
      netState.model = models.name;
      label.updateDisplay();
      this.refresh();
    });
    net.add({ file: () => pick('.onnx', (f) => void models.loadFile(f)) }, 'file').name('load file…');
    net
      .add(state, 'url')
      .name('model URL')
      .onFinishChange((u: string) => {
        if (u) void models.loadUrl(u);
      });
    net.add(viewer, 'enhancement').name('enhancement');

    const law = g.addFolder('Size law');
    const lit = g.addFolder('Lighting');
    const p = { ...viewer.params } as SplatParams;
    const apply = () => {
      try {
        viewer.setParams({ ...p, light_dir: [...p.light_dir] as [number, number, number] });
      } catch (err) {
        messages.error((err as Error).message);
      }
    };
    law.add(p, 'law', ['inverse', 'poly']).onChange(apply);
    law.add(p, 'lam', 0.0005, 0.05, 0.0005).onChange(apply);
    law.add(p, 'a', 0.05, 4, 0.05).onChange(apply);
    law.add(p, 'b', 0.5, 20, 0.1).onChange(apply);
    law.add(p, 'c', 0, 0.05, 0.0005).onChange(apply);
    law.add(p, 'd', 0, 0.02, 0.0001).onChange(apply);
    law.add(p, 'e', 0, 0.005, 0.00005).onChange(apply);
    law.add(p, 'scale', 0.1, 4, 0.05).name('point size ×').onChange(apply);
    law.add(p, 'shape', ['square', 'disk']).onChange(apply);
    law.add(p, 'orient', ['normal', 'camera']).onChange(apply);
    law.add(p, 'bend').name('bend to surface').onChange(apply);
    // vertices per side of a bent splat: 4 (18 triangles, what the default model trained on), 3 (8), 2 (as cheap as flat)
    law.add(p, 'patch', [2, 3, 4]).name('bend patch').onChange(apply);
    // depth slope of each splat: overlapping splats share pixels by the nearest point (0: flat squares)
    law.add(p, 'dome', 0, 2, 0.05).name('dome depth').onChange(apply);
    lit.add(p, 'lighting').onChange(apply);
    const dir = { x: p.light_dir[0], y: p.light_dir[1], z: p.light_dir[2] };
    for (const k of ['x', 'y', 'z'] as const) {
      lit
        .add(dir, k, -1, 1, 0.01)
        .name(`light ${k}`)
        .onChange(() => {
          p.light_dir = [dir.x, dir.y, dir.z];
          apply();
        });
    }
    lit.add(p, 'ambient', 0, 1, 0.01).onChange(apply);
    lit.add(p, 'specular', 0, 1, 0.01).onChange(apply);
    lit.add(p, 'shininess', 1, 128, 1).onChange(apply);
    lit
      .addColor({ bg: [...p.background] }, 'bg')
      .name('background')
      .onChange((c: number[]) => {
        p.background = [c[0], c[1], c[2]];
        apply();
      });
    this.params = p;
    this.viewer = viewer;

    const seq = g.addFolder('Sequence');
    const seqState = { fps: 10, loop: true, playing: true };
    seq.add(seqState, 'playing').onChange((v: boolean) =>
      loader.sequences.forEach((s) => {
        s.playing = v;
      }),
    );
    seq.add(seqState, 'fps', 1, 60, 1).onChange((v: number) =>
      loader.sequences.forEach((s) => {
        s.fps = v;
      }),
    );
    seq.add(seqState, 'loop').onChange((v: boolean) =>
      loader.sequences.forEach((s) => {
        s.loop = v;
      }),
    );

    // animation clip of the skinned (GLB) people
    const skinned = viewer.people.filter((q) => q.kind === 'skinned') as unknown as {
      clips: { name: string }[];
      clip: string;
      setClip(n: string): void;
    }[];
    if (skinned.length && skinned[0].clips.length) {
      const anim = g.addFolder('Animation');
      const clipState = { clip: skinned[0].clip };
      anim
        .add(
          clipState,
          'clip',
          skinned[0].clips.map((c) => c.name),
        )
        .onChange((name: string) => {
          for (const q of viewer.people)
            if (q.kind === 'skinned') (q as unknown as { setClip(n: string): void }).setClip(name);
        });
    }

    if (calibrate) {
      g.add(
        {
          calibrate: () => {
            // the button keeps focus otherwise, and Enter/Space (confirm) would press it again
            (document.activeElement as HTMLElement | null)?.blur();
            calibrate();
          },
        },
        'calibrate',
      ).name('calibrate size');
    }
    const stats = document.getElementById('stats');
    g.add(state, 'stats')
      .name('stats overlay')
      .onChange((v: boolean) => {
        if (stats) stats.style.visibility = v ? 'visible' : 'hidden';
      });
    law.close();
    lit.close();
    seq.close();
  }

  private params: SplatParams;
  private viewer: Viewer;

  /** Show params changed elsewhere (model metadata, XR size button). */
  refresh() {
    Object.assign(this.params, this.viewer.params);
    this.gui.controllersRecursive().forEach((c) => {
      c.updateDisplay();
    });
  }
}
