// Builds the dashboard: `node build.mjs OUTDIR` writes OUTDIR/index.html, OUTDIR/app.js (one
// minified bundle, uPlot and Cytoscape inside) and OUTDIR/app.css (all CSS, uPlot's too).
//
// The npm packages are found in NODE_PATH's first entry when it is set (CMake installs them
// in the build tree, away from these sources), else in node_modules beside this file.
import { createRequire } from 'node:module';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
const outDir = process.argv[2];
if (!outDir || process.argv.length > 3) {
  console.error('usage: node build.mjs OUTDIR');
  process.exit(2);
}

const nodeModules = (process.env.NODE_PATH || '').split(path.delimiter).find((p) => p.trim() !== '') || path.join(here, 'node_modules');
if (!fs.existsSync(path.join(nodeModules, 'esbuild'))) {
  console.error(`build.mjs: esbuild is not installed in ${nodeModules} (run npm ci there, or set NODE_PATH)`);
  process.exit(1);
}
const require = createRequire(path.join(nodeModules, '..', 'package.json'));
const esbuild = require('esbuild');

const src = path.join(here, 'src');
const result = await esbuild.build({
  entryPoints: { app: path.join(src, 'main.js') },
  bundle: true,
  minify: true,
  format: 'iife',
  target: ['es2020', 'chrome100', 'firefox100', 'safari15'],
  platform: 'browser',
  nodePaths: [nodeModules],
  outdir: path.resolve(outDir),
  write: false,
  legalComments: 'eof',
  logLevel: 'warning',
  charset: 'utf8',
  loader: { '.css': 'css' },
});

const wanted = new Map([['app.js', null], ['app.css', null]]);
for (const file of result.outputFiles) {
  const name = path.basename(file.path);
  if (!wanted.has(name)) {
    console.error(`build.mjs: unexpected output ${file.path}`);
    process.exit(1);
  }
  wanted.set(name, file.contents);
}
for (const [name, contents] of wanted) {
  if (!contents) {
    console.error(`build.mjs: esbuild produced no ${name}`);
    process.exit(1);
  }
}

fs.mkdirSync(outDir, { recursive: true });
const html = fs.readFileSync(path.join(src, 'index.html'));
fs.writeFileSync(path.join(outDir, 'index.html'), html);
fs.writeFileSync(path.join(outDir, 'app.js'), wanted.get('app.js'));
fs.writeFileSync(path.join(outDir, 'app.css'), wanted.get('app.css'));
const size = (name) => `${name} ${(fs.statSync(path.join(outDir, name)).size / 1024).toFixed(0)} KiB`;
console.log(`build.mjs: ${path.resolve(outDir)}: ${['index.html', 'app.js', 'app.css'].map(size).join(', ')}`);
