// The splat kernel: a particle's whole fan drawn at once, giving the pixels
// the triangle rasteriser gives it, for the fans where that can be shown.
//
// All vertices of a fan share one eye depth, so one clip w, and Gouraud
// interpolation is affine. When the snapped rim is convex, winds once around
// the snapped centre S0 with S0 strictly inside every rim edge, triangle k
// gives a pixel p it covers c * E_k(p) / E_k(S0) (E_k the rim edge's edge
// function), and that equals the pyramid c * max(0, min_j E_j(p) / E_j(S0)).
// Each interior pixel is covered by exactly one triangle (the top-left rule
// on the spokes), and pixels on the rim have the value 0 whoever covers them,
// so the pyramid is the fan's sum, up to float rounding (test_splat_raster
// states how much). Everything else (replace mode, several samples, clipping
// by the near or far plane or the guard band, unequal w, degenerate or
// non-convex snapped rims of tiny splats, more than max_kernel_rim rim
// vertices) takes the triangle path.
#pragma once
#include <cstdint>

#include "flame3d.h"
#include "rasterizer.hpp"
#include "splat.hpp"

namespace flame3d {

// Rim vertices the kernel handles (the paper's K is 10).
constexpr int max_kernel_rim = 16;

// A splat's fan in clip space as both paths draw it: out[0] the centre,
// out[1 + k] rim vertex k (room for 1 + K).
void fan_vertices(const flame_camera &cam, const Fan &fan, const Splat &s, ClipVertex out[]);

// A splat after setup: how it is drawn and its exact pixel bounds.
struct FanSetup {
    enum Kind : uint8_t {
        none,       // puts no pixel centre in the image
        triangles,  // the triangle path
        kernel,     // the kernel, rim offsets stored
        kernel_far  // the kernel, rim offsets too large to store: snapped again
    };
    Kind kind;
    int32_t cx, cy;  // snapped centre, 1/256 pixel (kernel kinds)
    int16_t rim[max_kernel_rim][2];  // rim vertex - centre, 1/256 pixel (kernel)
};

// Set up splat s for an image of width x height: its kind and, unless it
// takes the triangle path, its pixel bounds (s's x0..y1, narrowed to the
// snapped fan). kernel_allowed: the render allows the kernel at all
// (accumulation, one sample).
void setup_fan(const flame_camera &cam, const Fan &fan, Splat &s, int32_t width, int32_t height,
               bool kernel_allowed, FanSetup &out);

// The accumulator a tile's splats are added into: one plane per channel,
// rows of row_step floats, at least kernel_pad floats of slack after each
// row's last pixel (the kernel works on whole vectors).
constexpr int32_t kernel_pad = 16;
struct Planes {
    float *r, *g, *b;
    int32_t x0, y0, w, h;  // the tile, window coordinates; x0 a multiple of 16 (the kernel's vectors
                           // then lie on the image's 16-column grid, whatever the tile)
    int32_t row_step;      // >= w + kernel_pad
    // One plane instead of three, where every splat's colour is a multiple
    // of one colour (render.cpp's Tint): the kernel adds the splat's colour
    // channel weight_channel into weight, the same operations as into that
    // channel's plane, and leaves r, g and b alone.
    float *weight = nullptr;
    int weight_channel = 0;
};

// A kernel splat's edge lists, which do not depend on the tile: the rows
// below S0, through it and above it each take one (draw_fan_kernel).
struct KernelEdges {
    int n;  // at least 3 (repeated edges change no minimum)
    // The vector code's quadrants (below or above alone; 0: none): the list
    // is ordered so that [0, q) holds every edge whose wedge meets the open
    // quadrant left of S0 on this side, and [n - q, n) every one meeting the
    // right one. A pixel there lies in one of those wedges, whose edge gives
    // the minimum (inside the fan and out), so a vector wholly left or right
    // of S0 needs only q edges.
    int q;
    float a[16], b[16];
};
struct KernelTerms {
    KernelEdges below, through, above;
};
// A worker's cache of kernel splats' terms for one render, by splat index
// (direct-mapped): a splat in several tiles computes its terms once a worker
// instead of once a tile. Entries hold pure functions of the splat, so hits
// and misses change no pixel.
struct KernelTermsCache {
    static constexpr uint32_t size = 128;
    struct Entry {
        uint64_t render = 0;  // 0: empty
        uint32_t index = 0;
        KernelTerms terms;
    };
    uint64_t render = 0;  // the render now drawn: set by the renderer, never 0
    Entry entries[size];
};

// Add the kernel splat s (kind kernel or kernel_far) into the pixels of p it
// covers (into p.weight alone when it is set). It may add exact zeros to
// other pixels of the tile's rows and their slack (the vector code covers the
// fan's pixel rectangle in whole vectors), which changes no pixel's value.
// Returns the pixels it evaluated (the portable code's row spans, the vector
// code's whole vectors; tests compare them). The renderer's work counters do
// not use it: they count a fan once, whatever the tiles (RenderScratch).
// cache (may be null): the worker's, s being splat `index` of cache->render.
uint64_t draw_fan_kernel(const flame_camera &cam, const Fan &fan, const Splat &s,
                         const FanSetup &setup, int32_t width, int32_t height, const Planes &p,
                         KernelTermsCache *cache = nullptr, uint32_t index = 0);

// Which code the kernel runs (chosen once from the CPU): for tests, which
// compare the portable code with the vector one.
enum class KernelIsa { portable, avx512 };
KernelIsa kernel_isa();
void force_kernel_isa(KernelIsa isa);  // avx512 only where the CPU has it
// The vector code's quadrant kernels (a vector wholly left or right of the
// splat's centre sums only the edges it can take): on unless a test turns
// them off to compare.
void set_kernel_quadrants(bool on);

}  // namespace flame3d
