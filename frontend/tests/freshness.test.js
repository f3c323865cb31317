// Whether the plan on show is still for the working scenario: its fingerprint against the one
// the last validation returned.
import { describe, expect, it } from 'vitest';
import { freshness } from '../src/freshness.js';
import { state } from '../src/state.js';

const fp = { scenario: 'a'.repeat(64), terrain: 'b'.repeat(64) };

describe('a plan on show', () => {
  it('is current while the scenario validates to its fingerprint, out of date otherwise', () => {
    const plan = { fingerprint: fp };
    state.viewing = null;
    state.fingerprint = { ...fp };
    expect(freshness(plan)).toBe('current');
    state.fingerprint = undefined; // an edit not yet validated
    expect(freshness(plan)).toBe('checking');
    state.fingerprint = { ...fp, terrain: 'c'.repeat(64) }; // the DEM replaced
    expect(freshness(plan)).toBe('outdated');
    state.fingerprint = null; // the working scenario is invalid
    expect(freshness(plan)).toBe('outdated');
    expect(freshness({ fingerprint: null })).toBe('outdated'); // planned before fingerprints
  });

  it('is current when its own scenario is on show read-only', () => {
    state.viewing = { jobId: 'j', algorithm: 'gpso' };
    state.fingerprint = null;
    expect(freshness({ fingerprint: fp })).toBe('current');
    state.viewing = null;
  });
});
