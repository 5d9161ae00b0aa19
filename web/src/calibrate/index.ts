/** Size-law calibration for the viewer: judged mode (see calibration.ts for the host interface). */
export { Calibration, DEFAULT_DISTANCES } from './calibration';
export type { CalibrationHost, CalibrationOptions, CalibrationState, GamepadLike } from './calibration';
export { fitLaw, fitPoly, paramsJSON, samplesCSV, MIN_SAMPLES } from './fit';
export type { FitLawOptions, Sample } from './fit';
export { drawPlot, plotLayout } from './plot';
export type { PlotLayout } from './plot';
export { startCalibration, viewerHost } from './viewerHost';
