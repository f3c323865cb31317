// The fleet panel's logic: the connection rule's words, the vehicles as assigned, what keeps an
// upload back, the summary and the advice after one.
import { describe, expect, it } from 'vitest';
import {
  advice,
  ago,
  armedOnes,
  assignments,
  connectionProblem,
  endurance,
  notReady,
  probeOf,
  summary,
  unassigned,
  uploadBlockers,
  vehicleFacts,
} from '../src/fleet.js';

// The server's rule for connection strings, as its OpenAPI publishes it (gpso.vehicle.link).
const PORT =
  '([1-9][0-9]{0,3}|[1-5][0-9]{4}|6[0-4][0-9]{3}|65[0-4][0-9]{2}|655[0-2][0-9]|6553[0-5])';
const RULE = new RegExp(
  `^(udpin|udpout|udp|tcp):[A-Za-z0-9.-]+:${PORT}$|^/dev/tty[A-Za-z0-9]+(:(9600|57600|115200))?$`,
);

describe('connection strings', () => {
  it('are checked by the server’s rule, in its words', () => {
    expect(connectionProblem('udpout:127.0.0.1:14550', RULE)).toBe('');
    expect(connectionProblem('/dev/ttyUSB0:57600', RULE)).toBe('');
    expect(connectionProblem('', RULE)).toBe('no vehicle connection');
    expect(connectionProblem('udpout:127.0.0.1:70000', RULE)).toBe(
      'port 70000 is outside 1..65535',
    );
    expect(connectionProblem('/dev/ttyUSB0:1234', RULE)).toMatch('baud rate 1234');
    expect(connectionProblem('file:/etc/passwd', RULE)).toMatch('expected udpin:/udpout:/tcp');
  });

  it('before the rule is known, only an empty one is refused', () => {
    expect(connectionProblem('anything', null)).toBe('');
  });
});

describe('the vehicles', () => {
  const uavs = [{ id: 'leader' }, { id: 'f1' }, { id: 'f2' }];

  it('are as kept in the browser, else unassigned with the UAV’s place as system id', () => {
    const saved = { f1: { connection: 'udpout:127.0.0.1:14551', system_id: 7 } };
    expect(assignments(uavs, saved)).toEqual([
      { uav_id: 'leader', connection: '', system_id: 1 },
      { uav_id: 'f1', connection: 'udpout:127.0.0.1:14551', system_id: 7 },
      { uav_id: 'f2', connection: '', system_id: 3 },
    ]);
  });

  it('a probe counts only for the link it was made on', () => {
    const v = { uav_id: 'f1', connection: 'udpout:127.0.0.1:14551', system_id: 2 };
    const probes = new Map([['f1', { ...v, ready: true, problems: [] }]]);
    expect(probeOf(probes, v)).not.toBeNull();
    expect(probeOf(probes, { ...v, system_id: 3 })).toBeNull();
  });

  it('what keeps each assigned one from being ready is named; the others have no vehicle', () => {
    const list = [
      { uav_id: 'leader', connection: 'udpout:127.0.0.1:1', system_id: 1 },
      { uav_id: 'f1', connection: 'udpout:127.0.0.1:2', system_id: 2 },
      { uav_id: 'f2', connection: '', system_id: 3 },
    ];
    const probes = new Map([
      ['leader', { ...list[0], ready: true, problems: [] }],
      ['f1', { ...list[1], ready: false, problems: ['no 3-D GPS fix'] }],
    ]);
    expect(notReady(list, probes, (c) => connectionProblem(c, RULE))).toEqual([
      'f1: no 3-D GPS fix',
    ]);
    expect(unassigned(list)).toEqual(['f2']);
  });

  it('a disabled upload says every reason, in the operator’s words', () => {
    const none = {
      outdated: false,
      unsafe: false,
      running: false,
      assigned: 3,
      badConnections: [],
      waiting: false,
      armed: [],
    };
    expect(uploadBlockers(none)).toEqual([]);
    expect(
      uploadBlockers({ ...none, outdated: true, waiting: true, armed: ['f1'], assigned: 0 }),
    ).toEqual([
      'the plan is out of date: replan, or tick the override above',
      'no UAV has a vehicle: give each a connection',
      'not every vehicle is ready (see above)',
      'f1 armed (see above)',
    ]);
    expect(uploadBlockers({ ...none, outdated: true, acceptOutdated: true })).toEqual([]);
    expect(uploadBlockers({ ...none, badConnections: ["f2's connection"] })).toEqual([
      "fix f2's connection",
    ]);
  });

  it('when each was last checked and heard', () => {
    expect(ago(1000, 4400)).toBe('3 s ago');
    expect(ago(0, 600_000)).toBe('10 min ago');
  });
});

describe('after an upload', () => {
  it('says over the whole plan how many drones verified; red unless all did', () => {
    const outcomes = new Map([
      ['leader', { uav_id: 'leader', status: 'verified' }],
      ['f1', { uav_id: 'f1', status: 'failed' }],
    ]);
    expect(summary(['leader', 'f1', 'f2'], outcomes)).toEqual({
      complete: false,
      text: '1 of 3 drones verified — f1, f2 not: the formation is incomplete — do not launch.',
    });
    outcomes.set('f1', { uav_id: 'f1', status: 'verified' });
    expect(summary(['leader', 'f1'], outcomes)).toEqual({
      complete: true,
      text: 'All 2 drones verified.',
    });
  });

  it('advises by the kind of failure', () => {
    expect(advice({ status: 'failed', message: 'no heartbeat from system 3' })).toMatch(
      'No heartbeat',
    );
    expect(advice({ status: 'unknown', message: 'vehicle rejected the mission' })).toMatch(
      'rejected an item',
    );
    expect(advice({ status: 'unknown', message: 'no answer after 4 of 25 items' })).toMatch(
      'link dropped',
    );
  });
});

describe('what a probe shows of a vehicle', () => {
  const probe = {
    autopilot: 'px4',
    vehicle_type: 'quadrotor',
    gps_fix: 3,
    satellites: 12,
    home_set: true,
    battery_percent: 87,
    armed: false,
    limits: { cruise_mps: 5, acceleration_mps2: 3, waypoint_radius_m: 10, rtl_altitude_m: 60 },
  };

  it('names its autopilot, GPS, home, battery and how it will fly', () => {
    expect(vehicleFacts(probe)).toBe(
      'px4 · quadrotor · GPS 3-D fix, 12 sats · home set · battery 87 % · flies 5 m/s, 3 m/s², radius 10 m, RTL 60 m',
    );
    expect(vehicleFacts({ ...probe, limits: null, gps_fix: 1 })).toBe(
      'px4 · quadrotor · no GPS fix, 12 sats · home set · battery 87 %',
    );
    const facts = (m) =>
      vehicleFacts({ ...probe, limits: null, ...m })
        .split(' · ')
        .at(-1);
    expect(facts({ mission_items: 25, mission_item: 3 })).toBe('holds 25 items, at 3');
    expect(facts({ mission_items: 0, mission_item: 0 })).toBe('no mission');
    const terrain =
      "terrain at 3 of the mission's 12 terrain-frame waypoints (40 4x4 grids pending)";
    expect(facts({ terrain })).toBe(terrain);
  });

  it('the armed ones are listed (their upload needs the third override)', () => {
    const list = [
      { uav_id: 'leader', connection: 'udpout:127.0.0.1:1', system_id: 1 },
      { uav_id: 'f1', connection: 'udpout:127.0.0.1:2', system_id: 2 },
    ];
    const probes = new Map([
      ['leader', { ...list[0], ...probe }],
      ['f1', { ...list[1], ...probe, armed: true }],
    ]);
    expect(armedOnes(list, probes)).toEqual(['f1']);
  });
});

describe('endurance', () => {
  it('a mission fits with a 20 % reserve of what the battery has', () => {
    // 20 min at 50 %: 600 s available, 480 s usable.
    expect(endurance(480, 20, 50)).toEqual({ fits: true, available_s: 600 });
    expect(endurance(481, 20, 50).fits).toBe(false);
    expect(endurance(960, 20, null).fits).toBe(true); // no battery reported: full
  });
});

describe('replanning from where the vehicles are', () => {
  it('moves each start to its vehicle and keeps its height', async () => {
    const { startsFromVehicles } = await import('../src/fly.js');
    const scenario = {
      uavs: [
        { id: 'a', start: [1, 2, 20] },
        { id: 'b', start: [5, 5, 30] },
      ],
    };
    const checks = [
      { uav: 'a', item: 'gps', ok: true },
      { uav: 'a', item: 'position', ok: false, x_m: 4.123, y_m: -1.5 },
      { uav: 'b', item: 'position', ok: true, x_m: 5.0, y_m: 5.01 },
    ];
    const moved = startsFromVehicles(scenario, checks);
    expect(moved.uavs.map((u) => u.start)).toEqual([
      [4.12, -1.5, 20],
      [5, 5.01, 30],
    ]);
    expect(scenario.uavs[0].start).toEqual([1, 2, 20]); // the working scenario is not touched
    expect(startsFromVehicles(scenario, checks.slice(0, 2))).toBeNull(); // b's position missing
  });
});
