// The certificate as the operator reads it: one row per check, and each path's highest point
// above the terrain (the band's ceiling, along the whole flight).
import { describe, expect, it } from 'vitest';
import { render } from '../src/dom.js';
import { checksTable } from '../src/safety.js';

const place = (uav, segment, time) => ({
  uavs: [uav],
  obstacle: null,
  segment,
  time_s: time,
  x_m: 0,
  y_m: 0,
  alt_amsl_m: 0,
});
const plan = {
  certificate: {
    checks: [
      {
        constraint: 'altitude_band',
        value_m: 47.2,
        limit_m: 50,
        margin_m: 2.8,
        passed: true,
        where: place('f1', 2, 21.5),
      },
    ],
    highest_agl: [
      { uav: 'leader', agl_m: 41.04, where: place('leader', 3, 30) },
      { uav: 'f1', agl_m: 47.2, where: place('f1', 2, 21.5) },
    ],
  },
};

describe('the certificate table', () => {
  it('names the ceiling as checked along the whole flight, and each path’s highest point', () => {
    const el = document.createElement('div');
    render(checksTable(plan), el);
    const row = el.querySelector('tr[data-constraint="altitude_band"]');
    expect(row.querySelector('th').textContent).toBe('Ceiling: height above terrain, whole flight');
    const rows = [...el.querySelectorAll('#highest-agl tbody tr')];
    expect(rows.map((r) => r.dataset.uav)).toEqual(['leader', 'f1']);
    expect(rows[1].textContent).toContain('47.20 m');
    expect(rows[1].textContent).toContain('f1, leg 2, t = 21.5 s');
    expect(el.querySelector('#highest-agl caption').textContent).toContain('ceiling 50 m');
  });
});
