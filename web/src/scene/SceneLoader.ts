/**
 * SceneLoader: turns scene.json (written by `pointlift view`) and user picks into
 * people in the viewer. A file that fails to load becomes a message in the page;
 * the viewer keeps running with whatever did load.
 */
import { PlyLoader } from '../io/PlyLoader';
import type { Messages } from '../ui/Messages';
import type { Progress } from '../ui/Progress';
import { CloudBuffers } from '../viewer/CloudBuffers';
import { CloudPerson } from '../viewer/CloudPerson';
import type { Person } from '../viewer/Person';
import { Sequence } from '../viewer/Sequence';
import { SequencePerson } from '../viewer/SequencePerson';
import type { Viewer } from '../viewer/Viewer';
import { mannequin } from './mannequin';

export interface SceneAsset {
  name: string;
  kind: 'ply' | 'glb' | 'sequence' | 'synthetic';
  url?: string;
  frames?: string[];
  /** synthetic: number of points */
  points?: number;
  seed?: number;
}

export interface SceneJson {
  version?: number;
  assets: SceneAsset[];
  model?: string | null;
}

export class SceneLoader {
  readonly ply = new PlyLoader();
  /** sources loaded (one person each before copies are made) */
  readonly sources: Person[] = [];
  readonly sequences: Sequence[] = [];
  /** points sampled on each GLB human (URL ?glb-points=N) */
  glbPoints = 20000;

  constructor(private viewer: Viewer, private messages: Messages, private progress: Progress) {}

  /** Load every asset; the first is placed as it is, others side by side along +X. */
  async load(scene: SceneJson, options: { count?: number } = {}): Promise<Person[]> {
    this.viewer.clear();
    this.sources.length = 0;
    this.sequences.length = 0;
    const results = await Promise.all(scene.assets.map((a) => this.loadAsset(a).catch((err: Error) => {
      this.messages.error(err.message);
      return null;
    })));
    const loaded = results.filter((p): p is Person => p !== null);
    this.sources.push(...loaded);
    if (options.count && options.count > 0) {
      this.placeCrowd(options.count);
    } else {
      let x = 0;
      loaded.forEach((p, i) => {
        if (i > 0) {
          const b = p.bounds();
          x += 0.9;
          p.object.position.set(x - b.center[0], 0, 0);
        }
        this.viewer.add(p);
      });
    }
    return loaded;
  }

  async loadAsset(a: SceneAsset): Promise<Person> {
    switch (a.kind) {
      case 'ply': {
        const cloud = await this.ply.load(a.url as string, a.name, this.progress.start());
        return new CloudPerson(a.name, new CloudBuffers(cloud), this.viewer.materials);
      }
      case 'synthetic':
        return new CloudPerson(a.name, new CloudBuffers(mannequin(a.points ?? 20000, a.seed ?? 1)), this.viewer.materials);
      case 'sequence':
        return this.loadSequence(a);
      case 'glb': {
        const { loadSkinnedPerson } = await import('../viewer/SkinnedPerson');
        return loadSkinnedPerson(a.url as string, a.name, this.viewer.materials, a.points ?? this.glbPoints, this.progress.start());
      }
      default:
        throw new Error(`${a.name}: unknown asset kind '${(a as SceneAsset).kind}'`);
    }
  }

  /** Load a PLY cloud the user picked (bytes already in the page) and add it. */
  async addFile(file: File): Promise<Person | null> {
    try {
      const cloud = await this.ply.parse(await file.arrayBuffer(), file.name, this.progress.start());
      const p = new CloudPerson(file.name, new CloudBuffers(cloud), this.viewer.materials);
      this.sources.push(p);
      this.viewer.add(p);
      return p;
    } catch (err) {
      this.messages.error((err as Error).message);
      return null;
    }
  }

  private async loadSequence(a: SceneAsset): Promise<Person> {
    const urls = a.frames ?? [];
    const seq = new Sequence(urls);
    const names = urls.map((u) => `${a.name}/${decodeURIComponent(u.split('/').pop() as string)}`);
    const tick = this.progress.start();
    // the first frame gates the person; the rest stream in, in order
    seq.frames[0] = new CloudBuffers(await this.ply.load(urls[0], names[0]));
    tick(1 / urls.length);
    this.sequences.push(seq);
    void (async () => {
      for (let i = 1; i < urls.length; i++) {
        try {
          seq.frames[i] = new CloudBuffers(await this.ply.load(urls[i], names[i]));
        } catch (err) {
          this.messages.error((err as Error).message);
        }
        tick((i + 1) / urls.length);
      }
      tick(1);
    })();
    return new SequencePerson(a.name, seq, this.viewer.materials);
  }

  /**
   * The stress scene: `count` people on a grid in front of the camera, cycling
   * through the loaded sources (or synthetic people when none loaded). Every
   * other person is dynamic: an animated source animates; a static one walks a
   * small circle, so both kinds are always in the scene.
   */
  placeCrowd(count: number) {
    const sources = this.sources.length ? this.sources : [
      new CloudPerson('synthetic', new CloudBuffers(mannequin(20000, 1)), this.viewer.materials),
    ];
    const cols = Math.ceil(Math.sqrt(count));
    const spacing = 1.2;
    for (let i = 0; i < count; i++) {
      const src = sources[i % sources.length];
      const person = i < sources.length ? src : src.clone();
      const b = person.bounds();
      const col = i % cols;
      const row = Math.floor(i / cols);
      const x = (col - (cols - 1) / 2) * spacing;
      const z = -row * spacing;
      person.object.position.set(x - b.center[0], -b.min[1], z - b.center[2]);
      if (person.kind === 'cloud' && i % 2 === 1) makeWalker(person, i);
      this.viewer.add(person);
    }
  }
}

/** Make a static person walk a small circle (the dynamic half of the crowd). */
function makeWalker(person: Person, seed: number) {
  const base = person.object.position.clone();
  const phase = seed * 1.7;
  const update = person.update.bind(person);
  (person as { update: Person['update'] }).update = (time: number, dt: number) => {
    update(time, dt);
    const a = time * 0.8 + phase;
    person.object.position.set(base.x + 0.25 * Math.cos(a), base.y, base.z + 0.25 * Math.sin(a));
  };
}
