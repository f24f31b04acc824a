// The one place that reads the server's compact samples: each row of a
// sample (the arrays of /api/stream's `frame` events and /api/frames) becomes
// an object with named fields here, and nowhere else.

import { STATES } from "./draw.js";

// A sample's vehicles: {id, x_c, y_c, theta, x_p, y_p, state, neighbour, u1, u2, lost}
// (neighbour: an id, or -1 when none was sensed; lost: bit 0 the Sense, bit 1 the Cmd).
export function vehiclesOf(sample) {
  return sample.v.map(([id, x_c, y_c, theta, x_p, y_p, status, neighbour, u1, u2, lost]) => ({
    id, x_c, y_c, theta, x_p, y_p, state: STATES[status], neighbour, u1, u2, lost,
  }));
}

// What each vehicle measured, in the sample's order: {phi, range, alpha}
// (range and alpha null without a neighbour in range); none when the sample has none.
export function sensesOf(sample) {
  return (sample.sense ?? []).map(([phi, range, alpha]) => ({ phi, range, alpha }));
}

// The pairs that came close in a sample: {a, b, x, y, d} (ids, midpoint, centre distance).
export function closeOf(sample) {
  return sample.close.map(([a, b, x, y, d]) => ({ a, b, x, y, d }));
}

// The replay's close approaches, each with its time: {t, a, b, x, y, d}.
export function closeSeriesOf(series) {
  return series.close.map(([t, a, b, x, y, d]) => ({ t, a, b, x, y, d }));
}
