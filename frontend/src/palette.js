/** One colour per UAV, in the order of the scenario's UAV list (the same as gpso.viz.PALETTE). */
const PALETTE = [
  '#1f77b4',
  '#ff7f0e',
  '#2ca02c',
  '#d62728',
  '#9467bd',
  '#8c564b',
  '#e377c2',
  '#7f7f7f',
  '#bcbd22',
  '#17becf',
];

/** The colour of the n-th UAV. */
export const colorOf = (n) => PALETTE[n % PALETTE.length];
