#include "rasterizer.hpp"

#include <algorithm>
#include <cmath>

namespace flame3d {
namespace {

constexpr double guard = clip_guard;
constexpr int max_poly = 9;  // a triangle clipped by 6 planes

struct Plane {
    double a, b, c, d;  // inside when a x + b y + c z + d w >= 0
};
constexpr Plane planes[6] = {
    {0, 0, 1, 1},       // near: z >= -w
    {0, 0, -1, 1},      // far: z <= w
    {1, 0, 0, guard},   {-1, 0, 0, guard},
    {0, 1, 0, guard},   {0, -1, 0, guard},
};

double side(const Plane &p, const ClipVertex &v) { return p.a * v.x + p.b * v.y + p.c * v.z + p.d * v.w; }

ClipVertex mix(const ClipVertex &a, const ClipVertex &b, double t) {
    ClipVertex r;
    r.x = a.x + (b.x - a.x) * t;
    r.y = a.y + (b.y - a.y) * t;
    r.z = a.z + (b.z - a.z) * t;
    r.w = a.w + (b.w - a.w) * t;
    // Linear in clip space is perspective-correct.
    for (int i = 0; i < 3; ++i) r.c[i] = static_cast<float>(a.c[i] + (b.c[i] - a.c[i]) * t);
    return r;
}

// Sutherland-Hodgman against one plane; returns the new vertex count.
int clip_polygon(const Plane &p, const ClipVertex *in, int n, ClipVertex *out) {
    int m = 0;
    for (int i = 0; i < n; ++i) {
        const ClipVertex &a = in[i], &b = in[(i + 1) % n];
        const double da = side(p, a), db = side(p, b);
        if (da >= 0) out[m++] = a;
        if ((da >= 0) != (db >= 0)) out[m++] = mix(a, b, da / (da - db));
    }
    return m;
}

struct Snapped {
    int64_t x, y;     // window position in 1/256 pixel
    float inv_w;      // 1/w for perspective-correct interpolation
    float c[3];
};

// Edge function of a -> b at p, exact: > 0 left of the edge (counter-clockwise
// interior, y up).
int64_t edge(const Snapped &a, const Snapped &b, int64_t px, int64_t py) {
    return (b.x - a.x) * (py - a.y) - (b.y - a.y) * (px - a.x);
}

// Top-left rule with y up and counter-clockwise order: the interior of a left
// edge is to its right, so it runs downward; a top edge is horizontal and runs
// toward -x. A centre exactly on one of these edges is inside.
bool top_left(const Snapped &a, const Snapped &b) {
    const int64_t dy = b.y - a.y, dx = b.x - a.x;
    return dy < 0 || (dy == 0 && dx < 0);
}

// Sample places, in 1/256 pixel from the pixel centre: 4 on a rotated grid
// (as Direct3D's 4x MSAA), 16 on a 4 x 4 grid, any other count the first
// points of the R2 sequence (Roberts 2018), a fixed low-discrepancy set.
constexpr int64_t pattern4[4][2] = {{-32, -96}, {96, -32}, {-96, 32}, {32, 96}};
constexpr int64_t grid4[4] = {-96, -32, 32, 96};


// The pixels [ix0, ix1] x [iy0, iy1] of a counter-clockwise triangle, with
// t.samples samples each: coverage and colour per sample, the mean per pixel.
void raster_samples(const Snapped &v0, const Snapped &v1, const Snapped &v2, int64_t area,
                    Tile &t, int64_t ix0, int64_t ix1, int64_t iy0, int64_t iy1) {
    const int n = t.samples;
    int64_t off[16][2];
    for (int s = 0; s < n; ++s) {
        if (n == 4) {
            off[s][0] = pattern4[s][0];
            off[s][1] = pattern4[s][1];
        } else if (n == 16) {
            off[s][0] = grid4[s % 4];
            off[s][1] = grid4[s / 4];
        } else {
            const double g = 1.32471795724474602596, a1 = 1.0 / g, a2 = 1.0 / (g * g);
            const double u = std::fmod(0.5 + a1 * s, 1.0), v = std::fmod(0.5 + a2 * s, 1.0);
            off[s][0] = std::llround(u * 256.0) - 128;
            off[s][1] = std::llround(v * 256.0) - 128;
        }
    }
    const Snapped *v[3] = {&v0, &v1, &v2};
    int64_t bias[3];
    for (int i = 0; i < 3; ++i) bias[i] = top_left(*v[(i + 1) % 3], *v[(i + 2) % 3]) ? 0 : -1;
    const float inv_area = 1.0f / static_cast<float>(area), weight = 1.0f / static_cast<float>(n);
    const int64_t ps = t.pixel_step, cs = t.channel_step, rs = t.row_step ? t.row_step : t.w * ps;
    uint64_t written = 0;
    for (int64_t iy = iy0; iy <= iy1; ++iy) {
        float *dst = t.accum + (iy - t.y0) * rs + (ix0 - t.x0) * ps;
        for (int64_t ix = ix0; ix <= ix1; ++ix, dst += ps) {
            float sum[3] = {0, 0, 0};
            int hits = 0;
            for (int s = 0; s < n; ++s) {
                const int64_t px = ix * 256 + 128 + off[s][0], py = iy * 256 + 128 + off[s][1];
                int64_t e[3];
                for (int i = 0; i < 3; ++i) e[i] = edge(*v[(i + 1) % 3], *v[(i + 2) % 3], px, py);
                if (((e[0] + bias[0]) | (e[1] + bias[1]) | (e[2] + bias[2])) < 0) continue;
                const float l0 = static_cast<float>(e[0]) * inv_area * v0.inv_w;
                const float l1 = static_cast<float>(e[1]) * inv_area * v1.inv_w;
                const float l2 = static_cast<float>(e[2]) * inv_area * v2.inv_w;
                const float norm = 1.0f / (l0 + l1 + l2);
                for (int c = 0; c < 3; ++c) sum[c] += (l0 * v0.c[c] + l1 * v1.c[c] + l2 * v2.c[c]) * norm;
                ++hits;
            }
            if (hits == 0) continue;
            // Without accumulation a triangle replaces what it covers of the
            // pixel: its share of the samples.
            const float cover = static_cast<float>(hits) * weight;
            for (int c = 0; c < 3; ++c) {
                float &d = dst[c * cs];
                d = t.replace ? d * (1.0f - cover) + sum[c] * weight : d + sum[c] * weight;
            }
            written += static_cast<uint64_t>(hits);
        }
    }
    t.pixels += written;
}

int64_t floor_div(int64_t a, int64_t b) { return a / b - ((a % b != 0) && (a < 0)); }
int64_t ceil_div(int64_t a, int64_t b) { return -floor_div(-a, b); }

void raster(Snapped v0, Snapped v1, Snapped v2, Tile &t) {
    int64_t area = edge(v0, v1, v2.x, v2.y);
    if (area == 0) return;
    if (area < 0) {  // no culling: make it counter-clockwise
        std::swap(v1, v2);
        area = -area;
    }
    const int64_t sub = 256, half = 128;
    // Pixels whose centre (i + 0.5) * 256 lies inside the bounds, in the tile.
    const int64_t minx = std::min({v0.x, v1.x, v2.x}), maxx = std::max({v0.x, v1.x, v2.x});
    const int64_t miny = std::min({v0.y, v1.y, v2.y}), maxy = std::max({v0.y, v1.y, v2.y});
    int64_t ix0 = ceil_div(minx - half, sub), ix1 = floor_div(maxx - half, sub);
    int64_t iy0 = ceil_div(miny - half, sub), iy1 = floor_div(maxy - half, sub);
    // Counted once, by the tile that holds the first pixel of its bounds in
    // the image (Tile::triangles): the same count however the image is cut.
    const int64_t cx = std::max<int64_t>(ix0, 0), cy = std::max<int64_t>(iy0, 0);
    if (cx > std::min<int64_t>(ix1, t.image_width - 1) || cy > std::min<int64_t>(iy1, t.image_height - 1)) return;
    const bool counted = cx >= t.x0 && cx < t.x0 + t.w && cy >= t.y0 && cy < t.y0 + t.h;
    ix0 = std::max<int64_t>(ix0, t.x0); iy0 = std::max<int64_t>(iy0, t.y0);
    ix1 = std::min<int64_t>(ix1, t.x0 + t.w - 1); iy1 = std::min<int64_t>(iy1, t.y0 + t.h - 1);
    t.triangles += counted;
    if (ix0 > ix1 || iy0 > iy1) return;

    // Edge i is opposite vertex i; bias makes "on a non-top-left edge" outside.
    const Snapped *v[3] = {&v0, &v1, &v2};
    int64_t bias[3], dx[3], dy[3], row[3];
    const int64_t px0 = ix0 * sub + half, py0 = iy0 * sub + half;
    for (int i = 0; i < 3; ++i) {
        const Snapped &a = *v[(i + 1) % 3], &b = *v[(i + 2) % 3];
        bias[i] = top_left(a, b) ? 0 : -1;
        dx[i] = -(b.y - a.y) * sub;  // change per pixel step in x
        dy[i] = (b.x - a.x) * sub;   // per step in y
        row[i] = edge(a, b, px0, py0) + bias[i];
    }
    const float inv_area = 1.0f / static_cast<float>(area);
    uint64_t written = 0;
    if (t.samples > 1) {
        raster_samples(v0, v1, v2, area, t, ix0, ix1, iy0, iy1);
        return;
    }
    const int64_t ps = t.pixel_step, cs = t.channel_step, rs = t.row_step ? t.row_step : t.w * ps;
    for (int64_t iy = iy0; iy <= iy1; ++iy) {
        int64_t e0 = row[0], e1 = row[1], e2 = row[2];
        float *dst = t.accum + (iy - t.y0) * rs + (ix0 - t.x0) * ps;
        for (int64_t ix = ix0; ix <= ix1; ++ix, dst += ps) {
            if ((e0 | e1 | e2) >= 0) {
                // Barycentrics from the unbiased edge values, then weighted by
                // 1/w (perspective-correct, as OpenGL interpolates).
                const float l0 = static_cast<float>(e0 - bias[0]) * inv_area * v0.inv_w;
                const float l1 = static_cast<float>(e1 - bias[1]) * inv_area * v1.inv_w;
                const float l2 = static_cast<float>(e2 - bias[2]) * inv_area * v2.inv_w;
                const float norm = 1.0f / (l0 + l1 + l2);
                if (t.replace) {
                    for (int c = 0; c < 3; ++c)
                        dst[c * cs] = (l0 * v0.c[c] + l1 * v1.c[c] + l2 * v2.c[c]) * norm;
                } else {
                    for (int c = 0; c < 3; ++c)
                        dst[c * cs] += (l0 * v0.c[c] + l1 * v1.c[c] + l2 * v2.c[c]) * norm;
                }
                ++written;
            }
            e0 += dx[0]; e1 += dx[1]; e2 += dx[2];
        }
        row[0] += dy[0]; row[1] += dy[1]; row[2] += dy[2];
    }
    t.pixels += written;
}

}  // namespace

void draw_triangle(const ClipVertex tri[3], Tile &tile) {
    // Trivially outside one plane: nothing to do.
    for (const Plane &p : planes)
        if (side(p, tri[0]) < 0 && side(p, tri[1]) < 0 && side(p, tri[2]) < 0) return;
    ClipVertex a[max_poly], b[max_poly];
    int n = 3;
    std::copy(tri, tri + 3, a);
    for (const Plane &p : planes) {
        bool all_in = true;
        for (int i = 0; i < n; ++i) all_in = all_in && side(p, a[i]) >= 0;
        if (all_in) continue;
        n = clip_polygon(p, a, n, b);
        std::copy(b, b + n, a);
        if (n < 3) return;
    }
    Snapped s[max_poly];
    for (int i = 0; i < n; ++i) {
        if (!snap_vertex(a[i], tile.image_width, tile.image_height, s[i].x, s[i].y)) return;
        s[i].inv_w = static_cast<float>(1.0 / a[i].w);
        for (int c = 0; c < 3; ++c) s[i].c[c] = a[i].c[c];
    }
    for (int i = 1; i + 1 < n; ++i) raster(s[0], s[i], s[i + 1], tile);
}

}  // namespace flame3d
