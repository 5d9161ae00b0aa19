/**
 * ModelManager: loading a network (URL or picked file). It reads the model's
 * metadata, switches the splats to the SplatParams the network was trained
 * with, and, when the in-browser inference module exists (web/src/nn/index.ts),
 * asks it for an Enhancer and plugs it in with viewer.setEnhancer.
 *
 * Contract with web/src/nn/index.ts (optional module):
 *   export async function createEnhancer(opts: { bytes: ArrayBuffer; meta: ModelMetadata;
 *     viewer: Viewer; name: string }): Promise<Enhancer>
 * A failure there is a message in the page; the viewer keeps rendering splats.
 */
import type { Enhancer } from '../viewer/Enhancer';
import type { Messages } from '../ui/Messages';
import type { Viewer } from '../viewer/Viewer';
import { inputChannelsOf, readMetadata, splatParamsOf, type ModelMetadata } from './metadata';

type NnModule = {
  createEnhancer?: (opts: {
    bytes: ArrayBuffer;
    meta: ModelMetadata;
    viewer: Viewer;
    name: string;
  }) => Promise<Enhancer>;
};
const nnModules = import.meta.glob<NnModule>('../nn/index.ts');

export class ModelManager {
  meta: ModelMetadata | null = null;
  name = '';
  readonly listeners = new Set<() => void>();

  constructor(
    private viewer: Viewer,
    private messages: Messages,
  ) {}

  async loadUrl(url: string): Promise<boolean> {
    const name = decodeURIComponent(url.split('/').pop() || url);
    try {
      const res = await fetch(url);
      if (!res.ok) throw new Error(`cannot download (HTTP ${res.status})`);
      return await this.load(await res.arrayBuffer(), name);
    } catch (err) {
      this.messages.error(`${name}: ${(err as Error).message}`);
      return false;
    }
  }

  async loadFile(file: File): Promise<boolean> {
    return this.load(await file.arrayBuffer(), file.name);
  }

  async load(bytes: ArrayBuffer, name: string): Promise<boolean> {
    let meta: ModelMetadata;
    try {
      meta = readMetadata(bytes);
      inputChannelsOf(meta); // 3 (RGB) or 4 (RGB + splat code), else a message and no model
      const params = splatParamsOf(meta);
      if (params) this.viewer.setParams({ ...params, scale: this.viewer.params.scale });
      else this.messages.info(`${name}: no pointlift.splat metadata; keeping the current size law`);
    } catch (err) {
      this.messages.error(`${name}: ${(err as Error).message}`);
      return false;
    }
    this.meta = meta;
    this.name = name;
    const loader = nnModules['../nn/index.ts'];
    if (loader) {
      try {
        const mod = await loader();
        if (mod.createEnhancer)
          this.viewer.setEnhancer(await mod.createEnhancer({ bytes, meta, viewer: this.viewer, name }));
      } catch (err) {
        this.viewer.setEnhancer(null);
        this.messages.error(`${name}: ${(err as Error).message}`);
      }
    }
    this.listeners.forEach((f) => {
      f();
    });
    return true;
  }
}
