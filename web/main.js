// The alhazen browser page: the crate's WGSL kernel on WebGPU.
//
// Interactive view (index.html): a camera view of a mirrored ball on a
// floor, with the glint placed by the crate's `reflection_point` and the
// light the ball throws onto the floor computed by the crate's plane-grid
// kernel; and the highlight map, the crate's environment-grid kernel's
// irradiance painted as `alhazen render` paints it. Drag in either view to
// move the light. Self-test (index.html?selftest): the environment grid of
// the generated self-test inputs, written as JSON into <pre id="selftest">
// for tests/browser.rs to compare with the CPU reference.

import { inferno, noLight, probeInputs, scene, selftest } from './generated/page.js';
import {
    createKernel, dispatchGrid, fetchText, gridResources, paramsOffset, paramsValue, shaderModule,
} from './kernel.js';

const $ = (id) => document.getElementById(id);
const query = new URLSearchParams(location.search);
const selftestMode = query.has('selftest');

// With `?hold` (tests/browser.rs), the page keeps a request to `hold` open
// until its work is done and then requests `done`, which the test's server
// takes as the signal to answer `hold`: headless Chromium's virtual time
// (--virtual-time-budget) stands still only while a request is pending, and
// GPU work does not count as pending.
const holding = query.has('hold');
if (holding) {
    fetch('hold', { cache: 'no-store' }).catch(() => {});
}
let released = false;
function release() {
    if (holding && !released) {
        released = true;
        fetch('done', { cache: 'no-store' }).catch(() => {});
    }
}

/** Shows a problem in the page instead of a blank canvas. */
function showMessage(text) {
    const box = $('message');
    box.textContent = text;
    box.hidden = false;
    $('views').hidden = true;
    if (selftestMode) {
        $('selftest').textContent = JSON.stringify({ error: text });
    }
    release();
}

class PageError extends Error {}

async function openDevice() {
    if (!navigator.gpu) {
        throw new PageError(
            'This browser does not offer WebGPU (navigator.gpu is missing), so the kernel cannot run here. '
            + 'Use a browser with WebGPU enabled (Chrome or Edge 113+, Safari 26+, Firefox 141+ on Windows), '
            + 'over http://localhost or https (WebGPU needs a secure context). Headless Chromium on Linux needs '
            + '--enable-unsafe-webgpu --enable-features=Vulkan.');
    }
    const adapter = await navigator.gpu.requestAdapter();
    if (!adapter) {
        throw new PageError(
            'WebGPU is present but no GPU adapter is available (requestAdapter() returned null): '
            + 'the GPU may be blocklisted or disabled. In Chromium, try --ignore-gpu-blocklist, '
            + 'or check chrome://gpu.');
    }
    const timestamps = adapter.features.has('timestamp-query');
    const device = await adapter.requestDevice({
        label: 'alhazen page',
        requiredFeatures: timestamps ? ['timestamp-query'] : [],
    });
    device.lost.then((info) => {
        // 'destroyed' is the page closing, not a failure.
        if (info.reason !== 'destroyed') {
            showMessage(`The GPU device was lost: ${info.message}`);
        }
    });
    device.addEventListener('uncapturederror', (e) => showMessage(`GPU error: ${e.error.message}`));
    const info = adapter.info || {};
    const name = [info.vendor, info.architecture, info.device, info.description]
        .filter((s) => s).join(' ') || 'unnamed adapter';
    return { device, name, timestamps };
}

async function readBack(device, source, size, label) {
    const buffer = device.createBuffer({
        label, size, usage: GPUBufferUsage.MAP_READ | GPUBufferUsage.COPY_DST,
    });
    const encoder = device.createCommandEncoder({ label });
    encoder.copyBufferToBuffer(source, 0, buffer, 0, size);
    device.queue.submit([encoder.finish()]);
    await buffer.mapAsync(GPUMapMode.READ);
    const copy = buffer.getMappedRange().slice(0);
    buffer.unmap();
    buffer.destroy();
    return copy;
}

/** Runs probe.wgsl: what the compiler does to the exact-arithmetic helpers. */
async function runProbe(device) {
    const reflection = await fetchText('generated/reflection.wgsl');
    const module = await shaderModule(device, 'probe', `${reflection}\n${await fetchText('probe.wgsl')}`);
    const pipeline = await device.createComputePipelineAsync({
        label: 'probe', layout: 'auto', compute: { module, entryPoint: 'probe' },
    });
    const input = new Float32Array(probeInputs);
    const inBuffer = device.createBuffer({
        label: 'probe in', size: input.byteLength, usage: GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_DST,
    });
    device.queue.writeBuffer(inBuffer, 0, input);
    const outBuffer = device.createBuffer({
        label: 'probe out', size: 16, usage: GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_SRC,
    });
    const encoder = device.createCommandEncoder({ label: 'probe' });
    const pass = encoder.beginComputePass({ label: 'probe' });
    pass.setPipeline(pipeline);
    pass.setBindGroup(0, device.createBindGroup({
        label: 'probe', layout: pipeline.getBindGroupLayout(0),
        entries: [{ binding: 0, resource: { buffer: inBuffer } }, { binding: 1, resource: { buffer: outBuffer } }],
    }));
    pass.dispatchWorkgroups(1);
    pass.end();
    device.queue.submit([encoder.finish()]);
    const outputs = new Float32Array(await readBack(device, outBuffer, 16, 'probe out'));
    return { inputs: Array.from(input), outputs: Array.from(outputs) };
}

/** The self-test: one dispatch, normals and statuses out as JSON. */
async function runSelftest(gpu) {
    const { device } = gpu;
    device.pushErrorScope('validation');
    const kernel = await createKernel(device, 'env');
    const res = gridResources(device, kernel, selftest, 'selftest');
    const encoder = device.createCommandEncoder({ label: 'selftest' });
    const pass = encoder.beginComputePass({ label: 'selftest kernel' });
    dispatchGrid(pass, kernel, res);
    pass.end();
    device.queue.submit([encoder.finish()]);
    const count = selftest.width * selftest.height;
    const normal4 = new Float32Array(await readBack(device, res.buffers.normal, count * 16, 'selftest normal'));
    const mask = new Uint32Array(await readBack(device, res.buffers.mask, count * 4, 'selftest mask'));
    const probe = await runProbe(device);
    const error = await device.popErrorScope();
    if (error) {
        throw new PageError(`self-test: ${error.message}`);
    }
    const normal = [];
    for (let i = 0; i < count; i++) {
        normal.push(normal4[4 * i], normal4[4 * i + 1], normal4[4 * i + 2]);
    }
    // JSON.stringify writes NaN as null; an f32 widened to a JavaScript
    // number prints with enough digits to come back exactly.
    $('selftest').textContent = JSON.stringify({
        adapter: gpu.name,
        width: selftest.width,
        height: selftest.height,
        normal,
        status: Array.from(mask),
        probe,
    });
    $('adapter').textContent = `${gpu.name}: self-test done, ${count} receivers`;
    release();
}

// ---- The interactive view ----

const sub = (a, b) => a.map((x, i) => x - b[i]);
const add = (a, b) => a.map((x, i) => x + b[i]);
const scale = (a, k) => a.map((x) => x * k);
const dot = (a, b) => a.reduce((s, x, i) => s + x * b[i], 0);
const norm = (a) => Math.sqrt(dot(a, a));
const unit = (a) => scale(a, 1 / norm(a));
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];

const centre = scene.sphere.slice(0, 3);
const radius = scene.sphere[3];
const toLocal = (p) => scale(sub(p, centre), 1 / radius);
const fromLocal = (p) => add(centre, scale(p, radius));

// Exposure of the camera view (per W/m²): the light the ball reflects onto
// the floor is far weaker than the lamp's direct light, so it is shown
// brighter (see the caption in index.html).
const DIRECT_EXPOSURE = 0.04;
const REFLECTED_EXPOSURE = 1.0;

/** `struct Camera` of camera.wgsl, packed. */
function cameraUniform(light, canvas) {
    const eye = fromLocal([-1, -6, 3]);
    const target = fromLocal([0, 0, -0.1]);
    const floor = scene.floor.world;
    const upWorld = unit(cross(floor.edge_u, floor.edge_v));
    const forward = unit(sub(target, eye));
    const right = unit(cross(forward, upWorld));
    const up = cross(right, forward);
    return new Float32Array([
        ...eye, 0, ...forward, 0, ...right, 0, ...up, 0,
        ...light, scene.light.intensity * DIRECT_EXPOSURE,
        ...centre, radius,
        ...floor.corner, REFLECTED_EXPOSURE,
        ...floor.edge_u, scene.floor.width,
        ...floor.edge_v, scene.floor.height,
        canvas.width, canvas.height, 0, 0,
    ]);
}

/** Map axes of the environment grid (unit, sphere-local) and its centre. */
function envFrame() {
    const field = (name) => paramsValue(scene.env.params, name).slice(0, 3);
    return {
        origin: field('origin'),
        u: unit(field('axis_u')),
        v: unit(field('axis_v')),
        w: unit(field('axis_w')),
    };
}

/** Where the light's direction falls on the map canvas, in pixels. */
function lightOnMap(light, canvas) {
    const f = envFrame();
    const d = unit(sub(toLocal(light), f.origin));
    const lon = Math.atan2(dot(d, f.v), dot(d, f.u));
    const lat = Math.asin(Math.max(-1, Math.min(1, dot(d, f.w))));
    return [(lon + Math.PI) / (2 * Math.PI) * canvas.width, (Math.PI / 2 - lat) / Math.PI * canvas.height];
}

/** `struct MapView` of map.wgsl, packed. */
function mapUniform(light, canvas) {
    const s = scene.env.scale;
    return new Float32Array([
        Math.log10(s.lo), Math.log10(s.hi), scene.env.width, scene.env.height,
        canvas.width, canvas.height, ...lightOnMap(light, canvas),
        ...noLight.map((c) => c / 255), 1,
    ]);
}

function drawColourBar(canvas, s) {
    const g = canvas.getContext('2d');
    const w = canvas.width;
    for (let x = 0; x < w; x++) {
        const c = inferno[Math.round(x / (w - 1) * 255)];
        g.fillStyle = `rgb(${c[0]},${c[1]},${c[2]})`;
        g.fillRect(x, 0, 1, 14);
    }
    g.fillStyle = '#222';
    g.font = '12px sans-serif';
    const lo = Math.log10(s.lo);
    const hi = Math.log10(s.hi);
    for (let k = Math.ceil(lo); k <= Math.floor(hi); k++) {
        const x = (k - lo) / (hi - lo) * (w - 1);
        g.fillRect(x, 14, 1, 4);
        g.textAlign = x < 20 ? 'left' : x > w - 20 ? 'right' : 'center';
        g.fillText(`1e${k}`, x, 30);
    }
}

/** A view's texture and the buffer it is read back through. */
function viewTarget(device, canvas) {
    const stride = Math.ceil((canvas.width * 4) / 256) * 256;
    return {
        canvas,
        stride,
        texture: device.createTexture({
            label: `${canvas.id} view`,
            size: [canvas.width, canvas.height],
            format: 'rgba8unorm',
            usage: GPUTextureUsage.RENDER_ATTACHMENT | GPUTextureUsage.COPY_SRC,
        }),
        read: device.createBuffer({
            label: `${canvas.id} readback`,
            size: stride * canvas.height,
            usage: GPUBufferUsage.MAP_READ | GPUBufferUsage.COPY_DST,
        }),
    };
}

/** Copies a view's pixels, once the GPU has drawn them, to its canvas. */
async function showView(t) {
    await t.read.mapAsync(GPUMapMode.READ);
    const rows = new Uint8Array(t.read.getMappedRange());
    const { width, height } = t.canvas;
    const image = new ImageData(width, height);
    for (let y = 0; y < height; y++) {
        image.data.set(rows.subarray(y * t.stride, y * t.stride + width * 4), y * width * 4);
    }
    t.read.unmap();
    t.canvas.getContext('2d').putImageData(image, 0, 0);
}

async function renderPipeline(device, label, code, entry, format) {
    const module = await shaderModule(device, label, code);
    return device.createRenderPipelineAsync({
        label,
        layout: 'auto',
        vertex: { module, entryPoint: 'fullscreen' },
        fragment: { module, entryPoint: entry, targets: [{ format }] },
    });
}

/** GPU time per frame from timestamp queries, when the adapter has them. */
function frameTimer(device, enabled) {
    if (!enabled) {
        return null;
    }
    const querySet = device.createQuerySet({ label: 'frame timestamps', type: 'timestamp', count: 4 });
    const resolve = device.createBuffer({
        label: 'frame timestamps resolve', size: 32,
        usage: GPUBufferUsage.QUERY_RESOLVE | GPUBufferUsage.COPY_SRC,
    });
    const read = device.createBuffer({
        label: 'frame timestamps read', size: 32, usage: GPUBufferUsage.MAP_READ | GPUBufferUsage.COPY_DST,
    });
    return { querySet, resolve, read, busy: false };
}

async function runInteractive(gpu) {
    const { device } = gpu;
    // Each view is drawn into a texture and copied to a 2D canvas, which
    // also works where the browser cannot present a WebGPU canvas (headless
    // Chromium on SwiftShader cannot).
    const format = 'rgba8unorm';
    const cameraCanvas = $('camera');
    const mapCanvas = $('map');
    const targets = [cameraCanvas, mapCanvas].map((c) => viewTarget(device, c));
    const reflection = await fetchText('generated/reflection.wgsl');
    const [envKernel, planeKernel] = await Promise.all([createKernel(device, 'env'), createKernel(device, 'plane')]);
    const env = gridResources(device, envKernel, scene.env, 'environment map');
    const floor = gridResources(device, planeKernel, scene.floor, 'floor');

    // The light, prepared on the GPU by the crate's prepare_light.
    const prepareModule = await shaderModule(device, 'prepare light', `${reflection}\n${await fetchText('prepare.wgsl')}`);
    const prepare = await device.createComputePipelineAsync({
        label: 'prepare light', layout: 'auto', compute: { module: prepareModule, entryPoint: 'prepare' },
    });
    const lightBuffer = device.createBuffer({
        label: 'light', size: 16, usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST,
    });
    const preparedBuffer = device.createBuffer({
        label: 'prepared light', size: 64, usage: GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_SRC,
    });
    const prepareGroup = device.createBindGroup({
        label: 'prepare light', layout: prepare.getBindGroupLayout(0),
        entries: [{ binding: 0, resource: { buffer: lightBuffer } }, { binding: 1, resource: { buffer: preparedBuffer } }],
    });

    const camera = await renderPipeline(device, 'camera view', `${reflection}\n${await fetchText('camera.wgsl')}`, 'view', format);
    const cameraBuffer = device.createBuffer({
        label: 'camera', size: 160, usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST,
    });
    const cameraGroup = device.createBindGroup({
        label: 'camera view', layout: camera.getBindGroupLayout(0),
        entries: [{ binding: 0, resource: { buffer: cameraBuffer } }, { binding: 1, resource: { buffer: floor.buffers.irradiance } }],
    });
    const map = await renderPipeline(device, 'highlight map', await fetchText('map.wgsl'), 'view_map', format);
    const mapBuffer = device.createBuffer({
        label: 'map view', size: 48, usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST,
    });
    const palette = new Float32Array(inferno.flatMap((c) => [c[0] / 255, c[1] / 255, c[2] / 255, 1]));
    const paletteBuffer = device.createBuffer({
        label: 'inferno', size: palette.byteLength, usage: GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_DST,
    });
    device.queue.writeBuffer(paletteBuffer, 0, palette);
    const mapGroup = device.createBindGroup({
        label: 'highlight map', layout: map.getBindGroupLayout(0),
        entries: [
            { binding: 0, resource: { buffer: mapBuffer } },
            { binding: 1, resource: { buffer: env.buffers.irradiance } },
            { binding: 2, resource: { buffer: paletteBuffer } },
        ],
    });
    drawColourBar($('colourbar'), scene.env.scale);
    const timer = frameTimer(device, gpu.timestamps);

    const receivers = scene.env.width * scene.env.height + scene.floor.width * scene.floor.height;
    let light = scene.light.position.slice();
    let dirty = true;
    let inFlight = false;
    const fields = ['light', 'light_dir', 'light_u', 'light_terms'];

    function frame() {
        dirty = false;
        device.queue.writeBuffer(lightBuffer, 0, new Float32Array([...toLocal(light), 1]));
        device.queue.writeBuffer(cameraBuffer, 0, cameraUniform(light, cameraCanvas));
        device.queue.writeBuffer(mapBuffer, 0, mapUniform(light, mapCanvas));
        const encoder = device.createCommandEncoder({ label: 'frame' });
        const ts = (begin, end) => (timer ? {
            timestampWrites: {
                querySet: timer.querySet,
                ...(begin === undefined ? {} : { beginningOfPassWriteIndex: begin }),
                ...(end === undefined ? {} : { endOfPassWriteIndex: end }),
            },
        } : {});
        let pass = encoder.beginComputePass({ label: 'prepare light', ...ts(0, undefined) });
        pass.setPipeline(prepare);
        pass.setBindGroup(0, prepareGroup);
        pass.dispatchWorkgroups(1);
        pass.end();
        fields.forEach((name, i) => {
            for (const res of [env, floor]) {
                encoder.copyBufferToBuffer(preparedBuffer, 16 * i, res.buffers.params, paramsOffset(name), 16);
            }
        });
        pass = encoder.beginComputePass({ label: 'alhazen kernels', ...ts(1, 2) });
        dispatchGrid(pass, envKernel, env);
        dispatchGrid(pass, planeKernel, floor);
        pass.end();
        const views = [[camera, cameraGroup], [map, mapGroup]];
        views.forEach(([pipeline, group], i) => {
            const rpass = encoder.beginRenderPass({
                label: pipeline.label,
                colorAttachments: [{
                    view: targets[i].texture.createView(),
                    loadOp: 'clear', storeOp: 'store', clearValue: [0, 0, 0, 1],
                }],
                ...(i === 1 ? ts(undefined, 3) : {}),
            });
            rpass.setPipeline(pipeline);
            rpass.setBindGroup(0, group);
            rpass.draw(3);
            rpass.end();
            const t = targets[i];
            encoder.copyTextureToBuffer({ texture: t.texture }, { buffer: t.read, bytesPerRow: t.stride },
                [t.canvas.width, t.canvas.height]);
        });
        const measure = timer && !timer.busy;
        if (measure) {
            encoder.resolveQuerySet(timer.querySet, 0, 4, timer.resolve, 0);
            encoder.copyBufferToBuffer(timer.resolve, 0, timer.read, 0, 32);
        }
        const start = performance.now();
        device.queue.submit([encoder.finish()]);
        inFlight = true;
        const shown = Promise.all(targets.map(showView)).then(() => { inFlight = false; });
        const [x, y, z] = light;
        $('light').textContent = `light at (${x.toFixed(2)}, ${y.toFixed(2)}, ${z.toFixed(2)}), `
            + `${norm(sub(light, centre)).toFixed(2)} from the ball's centre`;
        if (measure) {
            timer.busy = true;
            const read = timer.read.mapAsync(GPUMapMode.READ).then(() => {
                const t = new BigInt64Array(timer.read.getMappedRange().slice(0));
                timer.read.unmap();
                timer.busy = false;
                const ms = (a, b) => (Number(t[b] - t[a]) / 1e6).toFixed(2);
                $('timing').textContent = `GPU time per frame ${ms(0, 3)} ms, of which the two kernels `
                    + `${ms(1, 2)} ms (timestamp queries; ${receivers} receivers)`;
            });
            Promise.all([read, shown]).then(release);
        } else if (!timer) {
            shown.then(() => {
                $('timing').textContent = `time per frame ${(performance.now() - start).toFixed(1)} ms `
                    + '(submit to the views shown, on the CPU clock: this adapter has no timestamp queries)';
                release();
            });
        }
    }

    function loop() {
        if (dirty && !inFlight) {
            frame();
        }
        requestAnimationFrame(loop);
    }

    function moveLight(next) {
        const local = toLocal(next);
        if (norm(local) > 1.05) {
            light = next;
            dirty = true;
        }
    }

    // Dragging in the camera view orbits the light around the ball.
    let drag = null;
    // Capture keeps a drag going outside the canvas; a synthetic pointer
    // (scripted events) cannot be captured, which is no reason to fail.
    const capture = (canvas, e) => {
        try {
            canvas.setPointerCapture(e.pointerId);
        } catch {
            // not capturable
        }
    };
    cameraCanvas.addEventListener('pointerdown', (e) => {
        drag = [e.clientX, e.clientY];
        capture(cameraCanvas, e);
    });
    cameraCanvas.addEventListener('pointerup', () => { drag = null; });
    cameraCanvas.addEventListener('pointermove', (e) => {
        if (!drag) return;
        const [dx, dy] = [e.clientX - drag[0], e.clientY - drag[1]];
        drag = [e.clientX, e.clientY];
        const l = sub(light, centre);
        const r = norm(l);
        const azimuth = Math.atan2(l[1], l[0]) - dx * 0.01;
        const elevation = Math.max(-1.5, Math.min(1.5, Math.asin(l[2] / r) - dy * 0.01));
        moveLight(add(centre, scale([Math.cos(elevation) * Math.cos(azimuth),
            Math.cos(elevation) * Math.sin(azimuth), Math.sin(elevation)], r)));
    });
    // Dragging on the map puts the light in that direction.
    let mapDrag = false;
    const pointAt = (e) => {
        // Position within the canvas's content box (inside its border).
        const rect = mapCanvas.getBoundingClientRect();
        const x = (e.clientX - rect.left - mapCanvas.clientLeft) / mapCanvas.clientWidth;
        const y = (e.clientY - rect.top - mapCanvas.clientTop) / mapCanvas.clientHeight;
        const lon = x * 2 * Math.PI - Math.PI;
        const lat = Math.PI / 2 - y * Math.PI;
        const f = envFrame();
        const dir = add(add(scale(f.u, Math.cos(lat) * Math.cos(lon)), scale(f.v, Math.cos(lat) * Math.sin(lon))),
            scale(f.w, Math.sin(lat)));
        const distance = norm(sub(toLocal(light), f.origin));
        moveLight(fromLocal(add(f.origin, scale(dir, distance))));
    };
    mapCanvas.addEventListener('pointerdown', (e) => {
        mapDrag = true;
        pointAt(e);
        capture(mapCanvas, e);
    });
    mapCanvas.addEventListener('pointerup', () => { mapDrag = false; });
    mapCanvas.addEventListener('pointermove', (e) => { if (mapDrag) pointAt(e); });
    $('distance').value = norm(toLocal(light));
    $('distance').addEventListener('input', (e) => {
        const d = Number(e.target.value);
        moveLight(add(centre, scale(unit(sub(light, centre)), d * radius)));
    });
    $('adapter').textContent = `adapter: ${gpu.name}`;
    loop();
}

async function main() {
    try {
        const gpu = await openDevice();
        if (selftestMode) {
            await runSelftest(gpu);
        } else {
            await runInteractive(gpu);
        }
    } catch (e) {
        showMessage(e instanceof PageError ? e.message : `The page failed: ${e.message || e}`);
        console.error(e);
    }
}

main();
