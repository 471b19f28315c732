// Rendering a flame: splats -> triangles -> the CPU rasteriser or a mesh.
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "buffer.hpp"
#include "flame3d.h"
#include "splat.hpp"
#include "splat_raster.hpp"
#include "tasks.hpp"

namespace flame3d {

class Simulation;

// One tile's accumulator: planes of `height` rows of `width` pixels with the
// kernel's slack after each: red, green, blue and the weight plane (one
// channel for all three where every splat's colour is a multiple of one
// colour). Planes 256 bytes more than their rows apart: 128 rows of 144 or
// 528 floats make a plane 18 or 66 times 4096 bytes, and the kernel's load of
// a pixel's green after the store of its red, at the same address modulo
// 4096, waited on that store (4K aliasing).
struct TileLayout {
    int32_t width, height, row_step;
    size_t plane_floats;
};
constexpr TileLayout tile_layout(int32_t width, int32_t height) {
    return {width, height, width + kernel_pad,
            static_cast<size_t>(width + kernel_pad) * static_cast<size_t>(height) + 64};
}

// Memory the renderer needs, reserved once at creation (and per worker in
// reserve_workers): a render allocates nothing, whatever the image size.
//
// The image is cut into tiles, grouped into at most max_bins bins (one tile
// each up to 8192 x 8192 pixels). Each splat is listed in every bin its pixel
// bounds touch, in splat order, as long as the entries (room for
// entries_per_splat per splat) last; the splats that do not fit go to the
// big list, which every bin scans too. A tile adds its splats in splat order
// whoever renders it, and a pixel's value does not depend on the tile it is
// in (the kernel's vectors lie on the image's 16-column grid, the triangle
// path's edge functions are exact), so the image is the same bit for bit for
// any thread count and either layout. Tiles are bands 512 pixels wide and
// 128 high (a splat cut by a tile's side costs a second set-up and shorter
// rows; one cut by its top or bottom only splits its rows: measured side by
// side, the candle's 512 x 512 frame on one thread took 99 to 102 us in bands
// of 512 x 128, 113 to 114 in tiles of 256 x 256), except where that leaves
// fewer than two tiles a worker to share: then 128 x 128. With more than one
// worker the tiles' rows start at the splats' median row (render.cpp's
// band_offset), not the image's.
struct RenderScratch {
    static constexpr TileLayout bands = tile_layout(512, 128), squares = tile_layout(128, 128);
    static constexpr int32_t max_tile_width = bands.width;
    static constexpr uint32_t max_bins = 4096;
    static constexpr uint32_t entries_per_splat = 4;
    using Layout = TileLayout;
    static constexpr Layout layout_for(uint32_t workers, int32_t image_width, int32_t image_height) {
        const int64_t tiles = (int64_t{image_width} + bands.width - 1) / bands.width *
                              ((int64_t{image_height} + bands.height - 1) / bands.height);
        return workers <= 1 || tiles >= 2 * int64_t{workers} ? bands : squares;
    }
    static constexpr size_t planes_per_worker = 4;
    static_assert(bands.row_step % 16 == 0 && bands.plane_floats % 16 == 0 && squares.row_step % 16 == 0 &&
                      squares.plane_floats % 16 == 0 && bands.plane_floats >= squares.plane_floats,
                  "rows of whole 64-byte lines; the bands' planes the larger");

    // (Buffers: written by each render before it reads them.)
    Buffer<Splat> splats;             // one per particle of capacity
    Buffer<FanSetup> setups;          // one per splat
    Vector<uint32_t> bin_start;  // max_bins + 1: each bin's first entry
    Vector<uint32_t> bin_fill;   // max_bins: a bin's next entry while binning
    Vector<uint32_t> bin_order;  // max_bins: the order the workers take the bins in
    Buffer<uint32_t> entries;         // splat indices, bin by bin
    Buffer<uint32_t> big;             // splats in no bin, in splat order
    // The workers' planes, each worker's sized for the bands (the larger
    // layout), and 64 bytes: the weight plane first, then red, green and
    // blue. Reserved, not written: a render zeroes what it will use that
    // tiles[0, zeroed) does not cover yet (the weight planes alone where
    // every splat takes the kernel and the colours are one tint), so a flame
    // never drawn on the CPU writes none of its 1.08 MB a worker, and a
    // candle 0.27 MB. Zero between renders.
    Buffer<float> tiles;
    size_t zeroed = 0;
    // Worker w's planes in layout l: 64-byte aligned, as are their rows (the
    // splat kernel's vectors then split no cache line).
    float *worker_planes(uint32_t w, const Layout &l) {
        const size_t skew = (64 - reinterpret_cast<uintptr_t>(tiles.data()) % 64) % 64 / sizeof(float);
        return tiles.data() + skew + static_cast<size_t>(w) * planes_per_worker * l.plane_floats;
    }
    // What a worker counts in a render: its work, and (while the splats are
    // set up) the pixel area of its splats by the row of their centre, in
    // row_buckets of the image's height, from which the bands' offset is
    // chosen (render.cpp).
    static constexpr int32_t row_buckets = 64;
    struct alignas(64) Work {
        uint64_t triangles = 0, pixels = 0;
        double area[row_buckets];
        bool triangle_splats;  // some splat takes the triangle path (set up with the area)
    };
    Vector<Work> work;  // per worker, summed after each render
    Vector<KernelTermsCache> terms;  // per worker
    uint64_t renders = 0;                 // renders so far: the caches' serial
    // The work of every render so far (flame_stats), the same whatever the
    // tiles (so for any thread count) and on every instruction set: the
    // triangle path counts its triangles after clipping whose bounds meet the
    // image, once each, and its pixel (or sample) writes; the splat kernel
    // counts a fan's K triangles and the pixels of its bounds, once a splat.
    uint64_t triangles = 0, pixels = 0;
    uint32_t big_count = 0;              // the last render's big list (tests)
    int32_t band_offset = 0;             // the last render's tile rows' offset (tests)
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
// the largest of the three. n <= RenderScratch::max_tile_width; reads up to 15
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
