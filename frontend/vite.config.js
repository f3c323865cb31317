// Vite bundles the client into dist/ (served by the backend at /); Vitest runs tests/*.test.js
// in happy-dom (a DOM in Node: the views' templates render and their inputs fire as in a browser).
import { defineConfig } from 'vite';

export default defineConfig({
  base: '/',
  build: { outDir: 'dist', emptyOutDir: true, assetsInlineLimit: 8192, chunkSizeWarningLimit: 800 },
  server: { proxy: { '/api': 'http://127.0.0.1:8000' } },
  test: { include: ['tests/**/*.test.js'], environment: 'happy-dom' },
});
