/** FrameStats: rolling frame times for the overlay, the headset panel and the test API. */
export interface StatsSummary {
  fps: number;
  frameMs: number;
  enhanceMs: number;
  points: number;
  frames: number;
}

export class FrameStats {
  private times: number[] = [];
  private stamps: number[] = [];
  private enhance: number[] = [];
  points = 0;
  frames = 0;
  constructor(private window = 60) {}

  add(frameMs: number, enhanceMs: number, points: number) {
    this.times.push(frameMs);
    this.enhance.push(enhanceMs);
    this.stamps.push(performance.now());
    for (const a of [this.times, this.enhance, this.stamps]) if (a.length > this.window) a.shift();
    this.points = points;
    this.frames++;
  }

  summary(): StatsSummary {
    const mean = (a: number[]) => (a.length ? a.reduce((s, x) => s + x, 0) / a.length : 0);
    const span = this.stamps.length > 1 ? this.stamps[this.stamps.length - 1] - this.stamps[0] : 0;
    return {
      fps: span > 0 ? (1000 * (this.stamps.length - 1)) / span : 0,
      frameMs: mean(this.times),
      enhanceMs: mean(this.enhance),
      points: this.points,
      frames: this.frames,
    };
  }
}
