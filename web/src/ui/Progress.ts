/** Progress: the loading bar at the top of the page (several loads share it). */
export class Progress {
  private loads = new Map<number, number>();
  private next = 1;
  constructor(private root: HTMLElement | null = document.getElementById('progress')) {}

  start(): (fraction: number) => void {
    const id = this.next++;
    this.loads.set(id, 0);
    this.draw();
    return (f: number) => {
      if (f >= 1) this.loads.delete(id);
      else this.loads.set(id, f);
      this.draw();
    };
  }

  /** fraction of all running loads, or 1 when idle */
  get fraction(): number {
    if (!this.loads.size) return 1;
    return [...this.loads.values()].reduce((s, f) => s + f, 0) / this.loads.size;
  }

  private draw() {
    if (!this.root) return;
    this.root.style.display = this.loads.size ? 'block' : 'none';
    (this.root.firstElementChild as HTMLElement).style.width = `${(100 * this.fraction).toFixed(1)}%`;
  }
}
