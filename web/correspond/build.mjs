// Bundles the page: node build.mjs OUTDIR [--node-modules DIR]
// writes OUTDIR/index.html, OUTDIR/app.js (src/main.js and three.js, one
// minified script) and OUTDIR/style.css. DIR is the node_modules folder that
// `npm ci` filled from package-lock.json (default: the one beside this file);
// CMake passes the one in its build folder, so the source tree stays clean.

import fs from 'node:fs';
import { createRequire } from 'node:module';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));

function usage(message) {
  console.error(`build.mjs: ${message}\nusage: node build.mjs OUTDIR [--node-modules DIR]`);
  process.exit(2);
}

const args = process.argv.slice(2);
let outDir = null;
let nodeModules = path.join(here, 'node_modules');
for (let i = 0; i < args.length; ++i) {
  if (args[i] === '--node-modules') {
    if (i + 1 >= args.length) usage('--node-modules needs a folder');
    nodeModules = path.resolve(args[++i]);
  } else if (args[i].startsWith('-')) {
    usage(`unknown option ${args[i]}`);
  } else if (outDir === null) {
    outDir = path.resolve(args[i]);
  } else {
    usage(`one OUTDIR only (got ${args[i]} too)`);
  }
}
if (outDir === null) usage('no OUTDIR');
if (!fs.existsSync(path.join(nodeModules, 'esbuild'))) {
  usage(`no esbuild in ${nodeModules}: run npm ci there first`);
}

// esbuild comes from that node_modules, not from wherever this script lies.
const esbuild = createRequire(import.meta.url)(path.join(nodeModules, 'esbuild'));

fs.mkdirSync(outDir, { recursive: true });
await esbuild.build({
  entryPoints: [path.join(here, 'src', 'main.js')],
  outfile: path.join(outDir, 'app.js'),
  bundle: true,
  format: 'iife',
  minify: true,
  target: ['es2022'],
  nodePaths: [nodeModules], // where `import 'three'` is found
  legalComments: 'eof', // three.js's licence notice stays in the bundle
  logLevel: 'warning',
});
for (const name of ['index.html', 'style.css']) {
  fs.copyFileSync(path.join(here, name), path.join(outDir, name));
}
const size = (name) => `${name} ${(fs.statSync(path.join(outDir, name)).size / 1024).toFixed(0)} KiB`;
console.log(`build.mjs: wrote ${outDir}: ${['index.html', 'app.js', 'style.css'].map(size).join(', ')}`);
