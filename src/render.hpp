// Rendering a flame: splats -> triangles -> the CPU rasteriser or a mesh.
#pragma once
#include <cstdint>
#include <vector>

#include "flame3d.h"
#include "splat.hpp"
#include "tasks.hpp"

namespace flame3d {

class Simulation;

// Memory the renderer needs, reserved once at creation.
struct RenderScratch {
    static constexpr int32_t tile_size = 64;
    std::vector<Splat> splats;  // one per particle of capacity
    std::vector<float> tile;    // tile_size^2 RGB floats
    uint64_t triangles = 0, pixels = 0;  // the work of every render so far
    const TaskSystem *tasks = &TaskSystem::serial();  // the workers a render runs on
    // Per-worker scratch for `workers` workers; only grows; may throw
    // std::bad_alloc and then changes nothing.
    void reserve_workers(uint32_t workers) { (void)workers; }
    explicit RenderScratch(uint32_t capacity)
        : splats(capacity), tile(static_cast<size_t>(tile_size) * tile_size * 3) {}
};

// Draw the flame into an 8-bit RGBA image, top row first (flame_render_rgba).
void render_rgba(const Simulation &sim, const flame_camera &cam, uint8_t *rgba, int32_t width,
                 int32_t height, int32_t stride_bytes, RenderScratch &scratch);

// The same image before the 8-bit conversion: the unclamped float sums, for
// callers who tone-map (flame_render_float).
void render_float(const Simulation &sim, const flame_camera &cam, float *rgba, int32_t width,
                  int32_t height, int32_t stride_bytes, RenderScratch &scratch);

// The triangles render_rgba draws, as world-space vertices (flame_build_mesh).
// Writes at most capacity vertices when out is not NULL; returns the number
// the whole mesh has.
uint64_t build_mesh(const Simulation &sim, const flame_camera &cam, flame_vertex *out,
                    uint64_t capacity, RenderScratch &scratch);

}  // namespace flame3d
