/**
 * Charts with uPlot: one helper per kind the client draws (lines per series, steps, bars).
 * A chart is redrawn by replacing it (the data sets are small); width follows its container.
 */
import uPlot from 'uplot';
import 'uplot/dist/uPlot.min.css';

const charts = new WeakMap();

/** An axis tick as the operator reads it: three significant digits, so that small values
 * (FFI ~ 0.001) are not all "0". */
export const tick = (v) =>
  v === 0 || Math.abs(v) >= 1000 ? String(Math.round(v)) : String(Number(v.toPrecision(3)));

function width(el) {
  return Math.max(320, el.clientWidth || el.parentElement?.clientWidth || 600);
}

/**
 * Draw `series` ([{label, color, values}]) against `x` in `el`.
 * options: {xLabel, yLabel, log, steps, bars, height}
 */
export function chart(
  el,
  x,
  series,
  { xLabel = '', yLabel = '', log = false, steps = false, bars = false, height = 240 } = {},
) {
  charts.get(el)?.destroy();
  el.replaceChildren();
  if (!x.length) return null;
  const paths = bars
    ? uPlot.paths.bars({ size: [0.8, 40] })
    : steps
      ? uPlot.paths.stepped({ align: 1 })
      : undefined;
  const opts = {
    width: width(el),
    height,
    scales: { x: { time: false }, y: log ? { distr: 3 } : {} },
    axes: [
      { label: xLabel },
      { label: yLabel, size: 70, values: log ? undefined : (_u, ticks) => ticks.map(tick) },
    ],
    series: [
      { label: xLabel },
      ...series.map((s) => ({
        label: s.label,
        stroke: s.color,
        width: 2,
        paths,
        fill: bars ? `${s.color}88` : undefined,
        points: { show: bars ? false : x.length < 40 },
        spanGaps: false,
      })),
    ],
    legend: { show: true },
  };
  const values = series.map((s) =>
    s.values.map((v) => (v === null || !Number.isFinite(v) || (log && v <= 0) ? null : v)),
  );
  const plot = new uPlot(opts, [x, ...values], el);
  charts.set(el, plot);
  return plot;
}
