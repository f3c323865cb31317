// The bundled triangle, as the editor holds a scenario (for the tests of the views' logic).
import { readFileSync } from 'node:fs';
import { resolve } from 'node:path';

// Vitest runs in frontend/: the checkout's scenarios/ is beside it.
const path = resolve(process.cwd(), '..', 'scenarios', 'triangle.json');

/** A fresh copy of the bundled triangle scenario. */
export const triangle = () => JSON.parse(readFileSync(path, 'utf8'));
