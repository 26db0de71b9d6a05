// The crate's kernel on a WebGPU device, driven only by what the crate
// generated (generated/page.js): the WGSL file of each variant, its
// bindings as naga reads them, its pipeline-overridable constants, each
// grid's `KernelParams` as words, and the byte offsets of `struct Params`.
// Nothing here knows a binding number or an offset of its own.

import { kernels, paramsLayout } from './generated/page.js';

/** The text of a file of the page (WGSL), relative to the page. */
export async function fetchText(path) {
    const response = await fetch(path);
    if (!response.ok) {
        throw new Error(`could not load ${path}: HTTP ${response.status}`);
    }
    return response.text();
}

/** A shader module, with its compilation errors turned into an exception. */
export async function shaderModule(device, label, code) {
    const module = device.createShaderModule({ label, code });
    const info = await module.getCompilationInfo();
    const errors = info.messages.filter((m) => m.type === 'error');
    if (errors.length > 0) {
        const text = errors.map((m) => `${m.lineNum}:${m.linePos} ${m.message}`).join('\n');
        throw new Error(`${label} does not compile:\n${text}`);
    }
    return module;
}

function paramsField(name) {
    const field = paramsLayout.fields.find((f) => f.name === name);
    if (!field) {
        throw new Error(`struct Params has no field ${name}`);
    }
    return field;
}

/** Byte offset of a field of `struct Params`. */
export function paramsOffset(name) {
    return paramsField(name).offset;
}

/** The value of a field of `struct Params` in generated words. */
export function paramsValue(words, name) {
    const field = paramsField(name);
    const bits = new Uint32Array(words);
    const view = field.type === 'f32' ? new Float32Array(bits.buffer) : bits;
    return Array.from(view.subarray(field.offset / 4, field.offset / 4 + field.count));
}

/**
 * Compiles kernel `key` of generated/page.js ('env' or 'plane') with its
 * overrides, on a bind-group layout built from its reflected bindings.
 */
export async function createKernel(device, key) {
    const spec = kernels[key];
    const label = `alhazen ${spec.variant}`;
    const module = await shaderModule(device, label, await fetchText(`generated/${spec.wgsl}`));
    const entries = spec.bindings.map((b) => ({
        binding: b.binding,
        visibility: GPUShaderStage.COMPUTE,
        buffer: {
            type: b.role === 'params' ? 'uniform' : b.writable ? 'storage' : 'read-only-storage',
        },
    }));
    const layout = device.createBindGroupLayout({ label, entries });
    const pipeline = await device.createComputePipelineAsync({
        label,
        layout: device.createPipelineLayout({ label, bindGroupLayouts: [layout] }),
        compute: { module, entryPoint: 'main', constants: spec.overrides },
    });
    return { spec, label, layout, pipeline };
}

/**
 * Buffers and bind group of one grid dispatch of `kernel`: a params
 * uniform, the environment table (when the kernel has one) and one buffer
 * per output, by output name (`normal`, `mask`, `irradiance`, ...).
 */
export function gridResources(device, kernel, grid, label) {
    const count = grid.width * grid.height;
    const buffers = {};
    const entries = [];
    for (const b of kernel.spec.bindings) {
        let buffer;
        if (b.role === 'params') {
            buffer = device.createBuffer({
                label: `${label} params`,
                size: b.size,
                usage: GPUBufferUsage.UNIFORM | GPUBufferUsage.COPY_DST,
            });
            // The crate's `KernelParams`, as words (generated/page.js).
            device.queue.writeBuffer(buffer, 0, new Uint32Array(grid.params));
        } else if (b.role === 'input') {
            const table = new Float32Array(grid.table.flat());
            buffer = device.createBuffer({
                label: `${label} ${b.name}`,
                size: table.byteLength,
                usage: GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_DST,
            });
            device.queue.writeBuffer(buffer, 0, table);
        } else {
            buffer = device.createBuffer({
                label: `${label} ${b.name}`,
                size: count * b.size,
                usage: GPUBufferUsage.STORAGE | GPUBufferUsage.COPY_SRC,
            });
        }
        buffers[b.role] = buffer;
        entries.push({ binding: b.binding, resource: { buffer } });
    }
    const bindGroup = device.createBindGroup({ label, layout: kernel.layout, entries });
    return { buffers, bindGroup, grid };
}

/** Records the dispatch of a whole grid (rows along y) into `pass`. */
export function dispatchGrid(pass, kernel, resources) {
    const { width, height } = resources.grid;
    pass.setPipeline(kernel.pipeline);
    pass.setBindGroup(0, resources.bindGroup);
    pass.dispatchWorkgroups(Math.ceil(width / kernel.spec.workgroupSize), height);
}
