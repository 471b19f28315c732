// Rendering a flame: splats -> triangles -> the CPU rasteriser or a mesh.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "flame3d.h"
#include "splat.hpp"
#include "splat_raster.hpp"
#include "tasks.hpp"

namespace flame3d {

class Simulation;

// Memory the renderer needs, reserved once at creation (and per worker in
// reserve_workers): a render allocates nothing, whatever the image size.
//
// The image is cut into tiles of tile_size^2 pixels, grouped into at most
// max_bins bins (one tile each up to 8192 x 8192 pixels). Each splat is
// listed in every bin its pixel bounds touch, in splat order, as long as the
// entries (room for entries_per_splat per splat) last; the splats that do not
// fit go to the big list, which every bin scans too. A tile adds its splats in
// splat order whoever renders it, so the image is the same bit for bit for
// any thread count.
struct RenderScratch {
    static constexpr int32_t tile_size = 128;
    static constexpr uint32_t max_bins = 4096;
    static constexpr uint32_t entries_per_splat = 4;
    // One tile's accumulator: planes of tile_size rows with the kernel's
    // slack after each: red, green, blue and the weight plane (one channel
    // for all three where every splat's colour is a multiple of one colour).
    static constexpr int32_t row_step = tile_size + kernel_pad;
    // Planes 256 bytes more than their rows apart: tile_size rows of
    // row_step floats make a plane 18 x 4096 bytes, and the kernel's load of
    // a pixel's green after the store of its red, at the same address modulo
    // 4096, waited on that store (4K aliasing).
    static constexpr size_t plane_floats = static_cast<size_t>(row_step) * tile_size + 64;
    static constexpr size_t planes_per_worker = 4;
    static_assert(row_step % 16 == 0 && plane_floats % 16 == 0, "rows of whole 64-byte lines");

    std::vector<Splat> splats;        // one per particle of capacity
    std::vector<FanSetup> setups;     // one per splat
    std::vector<uint32_t> bin_start;  // max_bins + 1: each bin's first entry
    std::vector<uint32_t> bin_fill;   // max_bins: a bin's next entry while binning
    std::vector<uint32_t> entries;    // splat indices, bin by bin
    std::vector<uint32_t> big;        // splats in no bin, in splat order
    std::vector<float> tiles;         // planes_per_worker * plane_floats per worker, and 64 bytes
    // Worker w's planes: 64-byte aligned, as are their rows (the splat
    // kernel's vectors then split no cache line).
    float *worker_planes(uint32_t w) {
        const size_t skew = (64 - reinterpret_cast<uintptr_t>(tiles.data()) % 64) % 64 / sizeof(float);
        return tiles.data() + skew + static_cast<size_t>(w) * planes_per_worker * plane_floats;
    }
    struct alignas(64) Work {
        uint64_t triangles = 0, pixels = 0;
    };
    std::vector<Work> work;  // per worker, summed after each render
    std::vector<KernelTermsCache> terms;  // per worker
    uint64_t renders = 0;                 // renders so far: the caches' serial
    // The work of every render so far (flame_stats): the triangle path
    // counts triangles rasterised per tile and pixel (or sample) writes; the
    // splat kernel counts a fan's K triangles for each tile its pixel bounds
    // touch, and the pixels it evaluates.
    uint64_t triangles = 0, pixels = 0;
    uint32_t big_count = 0;              // the last render's big list (tests)
    const TaskSystem *tasks = &TaskSystem::serial();  // the workers a render runs on
    bool kernel = true;  // false: every splat takes the triangle path (tests compare)
    bool one_plane = true;  // false: never the weight plane, always three (tests compare)
    // Per-worker scratch for `workers` workers; only grows; may throw
    // std::bad_alloc and then changes nothing.
    void reserve_workers(uint32_t workers);
    explicit RenderScratch(uint32_t capacity);
};

// Draw the flame into an 8-bit RGBA image, top row first (flame_render_rgba).
void render_rgba(const Simulation &sim, const flame_camera &cam, uint8_t *rgba, int32_t width,
                 int32_t height, int32_t stride_bytes, RenderScratch &scratch);

// The same image before the 8-bit conversion: the unclamped float sums, for
// callers who tone-map (flame_render_float).
void render_float(const Simulation &sim, const flame_camera &cam, float *rgba, int32_t width,
                  int32_t height, int32_t stride_bytes, RenderScratch &scratch);

// render_rgba's 8-bit conversion of n pixels of the planes' rows: each
// channel clamped to [0, 1] (NaN as 0), times 255, plus 0.5, truncated; alpha
// the largest of the three. n <= RenderScratch::tile_size; reads up to 15
// floats past the n. The code the CPU runs (kernel_isa()) or the given one
// (avx512 only where the CPU has it): for tests, which compare them.
void planes_to_rgba(const float *r, const float *g, const float *b, int32_t n, uint8_t *rgba);
void planes_to_rgba(const float *r, const float *g, const float *b, int32_t n, uint8_t *rgba, KernelIsa isa);
// The same from the weight plane: channel c is tint[c] * w[x].
void weight_to_rgba(const float *w, const float tint[3], int32_t n, uint8_t *rgba);
void weight_to_rgba(const float *w, const float tint[3], int32_t n, uint8_t *rgba, KernelIsa isa);

// Zero `rows` rows of `bytes` bytes each (a multiple of 4), the first at p,
// each `stride` bytes after the one before (negative: upwards in memory): the
// image's background and the planes' clearing. Vector stores (AVX-512 or
// SSE2, as kernel_isa() or the given isa says), not a memset call a row:
// glibc's costs about 15 ns for a row of 512 bytes on this project's machine
// against 4 for a loop of stores (docs/performance.md).
void zero_rows(unsigned char *p, size_t bytes, ptrdiff_t stride, int32_t rows);
void zero_rows(unsigned char *p, size_t bytes, ptrdiff_t stride, int32_t rows, KernelIsa isa);

// Where every splat's colour is a multiple of one colour: the colour ramp's
// stops are all multiples of one (the default ramp, the paper's rule, is),
// so C_n = C_max * ramp(x) is channel * tint for channel = C_n[weight_channel]
// and tint = C_max * stop / (C_max * stop)[weight_channel] (the largest, so
// tint[weight_channel] is 1 exactly and the others at most 1). The renderer
// then sums that one channel of the colours in one plane and tints it.
struct Tint {
    bool one_plane = false;
    int weight_channel = 0;
    float tint[3] = {1.0f, 1.0f, 1.0f};
};
Tint splat_tint(const Simulation &sim);

// The triangles render_rgba draws, as world-space vertices (flame_build_mesh).
// Writes at most capacity vertices when out is not NULL; returns the number
// the whole mesh has.
uint64_t build_mesh(const Simulation &sim, const flame_camera &cam, flame_vertex *out,
                    uint64_t capacity, RenderScratch &scratch);

}  // namespace flame3d
