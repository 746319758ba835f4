#!/usr/bin/env node
// The TF.js oracle of the backbone conversion: runs the original TF.js graph model (pure-JS CPU
// backend, float32) on a deterministic input and writes the outputs of chosen backbone nodes as
// raw little-endian float32, NHWC, so the LibTorch port can be compared with it.
//
//   node oracle.js MODEL_JSON OUT_DIR [--size H,W]      (default 512,512)
//
// Input, shape [1, H, W, 3], NHWC, RGB in 0..255 as float32, reproducible exactly in C++:
//   input[0][y][x][c] = (x * 7 + y * 13 + c * 101) % 256      (x column, y row, c channel)
// Writes OUT_DIR/input.f32, OUT_DIR/<short>.f32 for each node below, and OUT_DIR/outputs.json
// (name, node, shape, file of each; the formula; timings). Files are written to a temporary name
// and renamed.
'use strict';

const fs = require('fs');
const os = require('os');
const path = require('path');
const tf = require('@tensorflow/tfjs-core');
require('@tensorflow/tfjs-backend-cpu');
const tfconv = require('@tensorflow/tfjs-converter');

const kInputNode = 'tower_0/images';
// Short name -> graph node: the stem and the backbone at strides 8, 16, 32 (and the final 1x1).
const kOutputs = [
  ['stem', 'tower_0/MobilenetV3/Conv/hard_swish/mul_1'],        // stride 2, 16 ch
  ['c3', 'tower_0/MobilenetV3/expanded_conv_5/add'],            // stride 8, 32 ch
  ['c4', 'tower_0/MobilenetV3/expanded_conv_11/add'],           // stride 16, 88 ch
  ['c5', 'tower_0/MobilenetV3/expanded_conv_14/add'],           // stride 32, 120 ch
  ['extern1', 'tower_0/extern1/hard_swish/mul_1'],              // stride 32, 480 ch
];

function fail(message) {
  console.error(`tfjs-oracle: ${message}`);
  process.exit(1);
}

function parseArgs(argv) {
  const args = { size: [512, 512], positional: [] };
  for (let i = 0; i < argv.length; ++i) {
    if (argv[i] === '--size') {
      const m = /^(\d+),(\d+)$/.exec(argv[++i] || '');
      if (!m) fail('--size expects H,W (positive integers), e.g. --size 300,400');
      args.size = [Number(m[1]), Number(m[2])];
      if (args.size[0] < 1 || args.size[1] < 1 || args.size[0] > 8192 || args.size[1] > 8192) {
        fail(`--size ${argv[i]}: each side must be in 1..8192`);
      }
    } else if (argv[i] === '-h' || argv[i] === '--help') {
      console.log('usage: node oracle.js MODEL_JSON OUT_DIR [--size H,W]');
      process.exit(0);
    } else {
      args.positional.push(argv[i]);
    }
  }
  if (args.positional.length !== 2) fail('usage: node oracle.js MODEL_JSON OUT_DIR [--size H,W]');
  return args;
}

// model.json + its shards as tf.io.ModelArtifacts: the weight specs of all groups in order and
// the concatenation of all shards in the same order (TF.js' own loading semantics).
function readArtifacts(modelPath) {
  let model;
  try {
    model = JSON.parse(fs.readFileSync(modelPath, 'utf8'));
  } catch (e) {
    fail(`${modelPath}: ${e.code === 'ENOENT' ? 'not found' : e.message}`);
  }
  if (!model.modelTopology || !Array.isArray(model.weightsManifest)) {
    fail(`${modelPath}: not a TF.js graph model (no modelTopology or weightsManifest)`);
  }
  const weightSpecs = [];
  const buffers = [];
  for (const group of model.weightsManifest) {
    weightSpecs.push(...group.weights);
    for (const p of group.paths) {
      const file = path.join(path.dirname(modelPath), p);
      if (!fs.existsSync(file)) fail(`${modelPath}: shard file ${file} not found`);
      buffers.push(fs.readFileSync(file));
    }
  }
  const all = Buffer.concat(buffers);
  const weightData = all.buffer.slice(all.byteOffset, all.byteOffset + all.byteLength);
  return { model, artifacts: { modelTopology: model.modelTopology, weightSpecs, weightData,
                               format: model.format, generatedBy: model.generatedBy,
                               convertedBy: model.convertedBy, signature: model.signature } };
}

// The graph declares its input as 1x512x512x3 and TF.js rejects other shapes; for another size
// mark H and W unknown (-1), which changes nothing else in the graph.
function allowInputSize(artifacts, h, w) {
  const node = artifacts.modelTopology.node.find((n) => n.name === kInputNode);
  if (!node) fail(`the graph has no input node ${kInputNode}`);
  const dims = node.attr && node.attr.shape && node.attr.shape.shape && node.attr.shape.shape.dim;
  if (!dims || dims.length !== 4) return;
  if (Number(dims[1].size) === h && Number(dims[2].size) === w) return;
  dims[1].size = '-1';
  dims[2].size = '-1';
  const sig = artifacts.signature && artifacts.signature.inputs && artifacts.signature.inputs[kInputNode];
  if (sig && sig.tensorShape && sig.tensorShape.dim) {
    sig.tensorShape.dim[1].size = '-1';
    sig.tensorShape.dim[2].size = '-1';
  }
}

// input[0][y][x][c] = (x * 7 + y * 13 + c * 101) % 256, NHWC: index (y * W + x) * 3 + c.
function makeInput(h, w) {
  const data = new Float32Array(h * w * 3);
  for (let y = 0; y < h; ++y) {
    for (let x = 0; x < w; ++x) {
      for (let c = 0; c < 3; ++c) data[(y * w + x) * 3 + c] = (x * 7 + y * 13 + c * 101) % 256;
    }
  }
  return data;
}

function writeAtomically(file, data) {
  const temp = `${file}.tmp-${process.pid}`;
  fs.writeFileSync(temp, data);
  fs.renameSync(temp, file);
}

function f32Bytes(array) {
  return Buffer.from(array.buffer, array.byteOffset, array.byteLength);
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  const [modelPath, outDir] = args.positional;
  const [h, w] = args.size;
  if (os.endianness() !== 'LE') fail('this host is big-endian; the .f32 files must be little-endian');

  await tf.setBackend('cpu');
  await tf.ready();
  tf.backend().firstUse = false;  // silences the CPU backend's "install tfjs-node" banner
  const t0 = process.hrtime.bigint();
  const { artifacts } = readArtifacts(modelPath);
  allowInputSize(artifacts, h, w);
  const model = await tfconv.loadGraphModel(tf.io.fromMemory(artifacts));
  const t1 = process.hrtime.bigint();

  const inputData = makeInput(h, w);
  const input = tf.tensor4d(inputData, [1, h, w, 3], 'float32');
  const names = kOutputs.map(([, node]) => node);
  let results;
  try {
    results = model.execute({ [kInputNode]: input }, names);
  } catch (e) {
    fail(`${modelPath}: execute failed: ${e.message}`);
  }
  if (!Array.isArray(results)) results = [results];
  const values = await Promise.all(results.map((t) => t.data()));
  const t2 = process.hrtime.bigint();

  fs.mkdirSync(outDir, { recursive: true });
  writeAtomically(path.join(outDir, 'input.f32'), f32Bytes(inputData));
  const outputs = [];
  kOutputs.forEach(([name, node], i) => {
    if (results[i].dtype !== 'float32') fail(`${node}: dtype ${results[i].dtype}, expected float32`);
    const file = `${name}.f32`;
    writeAtomically(path.join(outDir, file), f32Bytes(values[i]));
    outputs.push({ name, node, shape: results[i].shape, file });
  });
  const seconds = (a, b) => Number(b - a) / 1e9;
  const summary = {
    model: path.resolve(modelPath),
    backend: tf.getBackend(),
    tfjs_version: tf.version_core,
    layout: 'NHWC, raw little-endian float32',
    input: {
      node: kInputNode, shape: [1, h, w, 3], file: 'input.f32',
      formula: 'input[0][y][x][c] = (x * 7 + y * 13 + c * 101) % 256',
    },
    outputs,
    seconds: { load: seconds(t0, t1), execute: seconds(t1, t2) },
  };
  writeAtomically(path.join(outDir, 'outputs.json'), JSON.stringify(summary, null, 2) + '\n');
  for (const o of outputs) console.log(`tfjs-oracle: ${o.name} ${o.node} [${o.shape.join(',')}]`);
  console.log(`tfjs-oracle: ${h}x${w} input, load ${summary.seconds.load.toFixed(1)} s, execute ` +
              `${summary.seconds.execute.toFixed(1)} s (${tf.getBackend()} backend); wrote ${outDir}`);
}

main().catch((e) => fail(e.stack || String(e)));
