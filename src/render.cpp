#include "render.hpp"

#include <algorithm>
#include <cstring>

#include "camera.hpp"
#include "rasterizer.hpp"
#include "simulation.hpp"

namespace flame3d {
namespace {

Fan make_fan(const Simulation &sim, const flame_camera &cam) {
    const Params &p = sim.scene().params;
    return Fan(cam, static_cast<int>(p[FLAME_PARAM_RENDER_TRIANGLES]),
               static_cast<float>(p[FLAME_PARAM_RENDER_RADIUS]));
}

// An eye-space point to clip space.
ClipVertex to_clip(const flame_camera &cam, const double e[3], const float c[3]) {
    const Vec4 q = transform(cam.proj, e[0], e[1], e[2], 1.0);
    return {q.x, q.y, q.z, q.w, {c[0], c[1], c[2]}};
}

uint8_t to_byte(float v) {
    const float c = std::min(std::max(v, 0.0f), 1.0f);
    return static_cast<uint8_t>(c * 255.0f + 0.5f);
}


// Rasterise every tile and hand each finished tile to write(tile): the one
// driver of both outputs.
template <class Write>
void render_tiles(const Simulation &sim, const flame_camera &cam, int32_t width, int32_t height,
                  RenderScratch &scratch, Write write) {
    const Fan fan = make_fan(sim, cam);
    const uint32_t n = collect_splats(sim, cam, fan, width, height, scratch.splats.data());
    const Params &p = sim.scene().params;
    const float black[3] = {0, 0, 0};
    const int32_t ts = RenderScratch::tile_size;
    for (int32_t ty = 0; ty < height; ty += ts) {
        for (int32_t tx = 0; tx < width; tx += ts) {
            Tile t{scratch.tile.data(), tx, ty, std::min(ts, width - tx), std::min(ts, height - ty),
                   width, height};
            t.replace = p[FLAME_PARAM_RENDER_ACCUMULATE] == 0.0;
            t.samples = static_cast<int>(p[FLAME_PARAM_RENDER_SAMPLES]);
            std::fill_n(t.accum, static_cast<size_t>(t.w) * t.h * 3, 0.0f);
            for (uint32_t i = 0; i < n; ++i) {
                const Splat &s = scratch.splats[i];
                if (s.x1 < t.x0 || s.x0 >= t.x0 + t.w || s.y1 < t.y0 || s.y0 >= t.y0 + t.h) continue;
                const ClipVertex centre = to_clip(cam, s.e, s.c);
                double r[3];
                fan.rim_eye(s.e, 0, r);
                ClipVertex first = to_clip(cam, r, black), prev = first;
                for (int k = 0; k < fan.triangles; ++k) {
                    ClipVertex next = first;
                    if (k + 1 < fan.triangles) {
                        fan.rim_eye(s.e, k + 1, r);
                        next = to_clip(cam, r, black);
                    }
                    const ClipVertex tri[3] = {centre, prev, next};
                    draw_triangle(tri, t);
                    prev = next;
                }
            }
            scratch.triangles += t.triangles;
            scratch.pixels += t.pixels;
            write(t);
        }
    }
}

}  // namespace

void render_rgba(const Simulation &sim, const flame_camera &cam, uint8_t *rgba, int32_t width,
                 int32_t height, int32_t stride_bytes, RenderScratch &scratch) {
    render_tiles(sim, cam, width, height, scratch, [&](const Tile &t) {
        // Window row y (bottom up) is image row height - 1 - y.
        for (int32_t y = 0; y < t.h; ++y) {
            uint8_t *dst = rgba + static_cast<size_t>(height - 1 - (t.y0 + y)) * stride_bytes +
                           static_cast<size_t>(t.x0) * 4;
            const float *src = t.accum + static_cast<size_t>(y) * t.w * 3;
            for (int32_t x = 0; x < t.w; ++x, src += 3, dst += 4) {
                dst[0] = to_byte(src[0]);
                dst[1] = to_byte(src[1]);
                dst[2] = to_byte(src[2]);
                dst[3] = std::max({dst[0], dst[1], dst[2]});
            }
        }
    });
}

void render_float(const Simulation &sim, const flame_camera &cam, float *rgba, int32_t width,
                  int32_t height, int32_t stride_bytes, RenderScratch &scratch) {
    render_tiles(sim, cam, width, height, scratch, [&](const Tile &t) {
        for (int32_t y = 0; y < t.h; ++y) {
            float *dst = reinterpret_cast<float *>(reinterpret_cast<unsigned char *>(rgba) +
                                                   static_cast<size_t>(height - 1 - (t.y0 + y)) * stride_bytes) +
                         static_cast<size_t>(t.x0) * 4;
            const float *src = t.accum + static_cast<size_t>(y) * t.w * 3;
            for (int32_t x = 0; x < t.w; ++x, src += 3, dst += 4) {
                dst[0] = src[0];
                dst[1] = src[1];
                dst[2] = src[2];
                dst[3] = std::max({src[0], src[1], src[2]});
            }
        }
    });
}

uint64_t build_mesh(const Simulation &sim, const flame_camera &cam, flame_vertex *out,
                    uint64_t capacity, RenderScratch &scratch) {
    const Fan fan = make_fan(sim, cam);
    const uint32_t n = collect_splats(sim, cam, fan, 0, 0, scratch.splats.data());
    const uint64_t total = static_cast<uint64_t>(n) * fan.triangles * 3;
    if (!out || capacity < total) return total;
    flame_vertex *v = out;
    for (uint32_t i = 0; i < n; ++i) {
        const Splat &s = scratch.splats[i];
        for (int k = 0; k < fan.triangles; ++k) {
            std::memcpy(v[0].position, s.p, sizeof s.p);
            std::memcpy(v[0].color, s.c, sizeof s.c);
            fan.rim(s.p, k, v[1].position);
            fan.rim(s.p, (k + 1) % fan.triangles, v[2].position);
            for (int c = 0; c < 3; ++c) v[1].color[c] = v[2].color[c] = 0.0f;
            v += 3;
        }
    }
    return total;
}

}  // namespace flame3d
