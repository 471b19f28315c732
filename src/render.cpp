#include "render.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define FLAME_RENDER_AVX512 1
#include <immintrin.h>
#endif

#include "rasterizer.hpp"
#include "simulation.hpp"

namespace flame3d {

RenderScratch::RenderScratch(uint32_t capacity)
    : splats(capacity),
      setups(capacity),
      bin_start(max_bins + 1),
      bin_fill(max_bins),
      bin_order(max_bins),
      entries(static_cast<size_t>(capacity) * entries_per_splat),
      big(capacity) {
    reserve_workers(1);
}

void RenderScratch::reserve_workers(uint32_t workers) {
    const size_t floats = static_cast<size_t>(workers) * planes_per_worker * bands.plane_floats + 16;
    if (tiles.size() >= floats && work.size() >= workers && terms.size() >= workers) return;
    // All or none: the new ones are built first, then swapped in.
    Buffer<float> t(std::max(floats, tiles.size()));  // zeroed by the renders, as they need it
    Vector<Work> w(std::max<size_t>(workers, work.size()));
    Vector<KernelTermsCache> c(std::max<size_t>(workers, terms.size()));
    tiles.swap(t);
    work.swap(w);
    terms.swap(c);
    zeroed = 0;
}

Tint splat_tint(const Simulation &sim) {
    Tint t;
    const Params &p = sim.scene().params;
    const ColorRamp &ramp = sim.scene().ramp;
    const double cmax[3] = {p[FLAME_PARAM_COLOR_R], p[FLAME_PARAM_COLOR_G], p[FLAME_PARAM_COLOR_B]};
    // C_max times the stop with the largest channel: every other must be a
    // multiple of it (the ramp between stops, and flat beyond them, then is).
    double u[3] = {0.0, 0.0, 0.0}, largest = 0.0;
    int m = 0;
    for (int i = 0; i < ramp.count; ++i)
        for (int c = 0; c < 3; ++c) {
            const double q = cmax[c] * ramp.stops[i].rgb[c];
            if (std::fabs(q) > largest) {
                largest = std::fabs(q);
                m = c;
                for (int d = 0; d < 3; ++d) u[d] = cmax[d] * ramp.stops[i].rgb[d];
            }
        }
    if (!(largest > 0.0)) return t;  // no colour anywhere: nothing is drawn
    for (int i = 0; i < ramp.count; ++i) {
        const double lambda = cmax[m] * ramp.stops[i].rgb[m] / u[m];
        for (int c = 0; c < 3; ++c)
            if (!(std::fabs(cmax[c] * ramp.stops[i].rgb[c] - lambda * u[c]) <= 1e-12 * largest)) return t;
    }
    t.one_plane = true;
    t.weight_channel = m;
    for (int c = 0; c < 3; ++c) t.tint[c] = c == m ? 1.0f : static_cast<float>(u[c] / u[m]);
    return t;
}

namespace {

Fan make_fan(const Simulation &sim, const flame_camera &cam) {
    const Params &p = sim.scene().params;
    return Fan(cam, static_cast<int>(p[FLAME_PARAM_RENDER_TRIANGLES]),
               static_cast<float>(p[FLAME_PARAM_RENDER_RADIUS]));
}

// The bins: groups of gw x gh tiles (powers of two), at most max_bins of them.
// The tiles' rows start oy above the image's (0 <= oy < th): tile row ty
// covers image rows [ty th - oy, (ty + 1) th - oy), cut to the image.
struct Bins {
    int32_t tiles_x, tiles_y, gw, gh, nx, ny, oy;
    int shift_x, shift_y;  // pixel -> bin: log2 of tw * gw, th * gh

    Bins(int32_t width, int32_t height, int32_t tw, int32_t th, int32_t offset_y = 0) {
        oy = offset_y;
        tiles_x = (width + tw - 1) / tw;
        tiles_y = (height + oy + th - 1) / th;
        gw = gh = 1;
        for (;;) {
            nx = (tiles_x + gw - 1) / gw;
            ny = (tiles_y + gh - 1) / gh;
            if (static_cast<int64_t>(nx) * ny <= RenderScratch::max_bins) break;
            if ((gw <= gh && gw < tiles_x) || gh >= tiles_y) gw *= 2;
            else gh *= 2;
        }
        constexpr auto pow2 = [](int32_t v) { return v > 0 && (v & (v - 1)) == 0; };
        static_assert(pow2(RenderScratch::bands.width) && pow2(RenderScratch::bands.height) &&
                          pow2(RenderScratch::squares.width) && pow2(RenderScratch::squares.height),
                      "tiles of powers of two");
        shift_x = shift_y = 0;
        while ((1 << shift_x) < tw * gw) ++shift_x;
        while ((1 << shift_y) < th * gh) ++shift_y;
    }
    uint32_t count() const { return static_cast<uint32_t>(nx * ny); }
    // The bins a splat's pixel bounds touch (shifts: this runs serially, three
    // times a splat).
    void range(const Splat &s, int32_t &bx0, int32_t &bx1, int32_t &by0, int32_t &by1) const {
        bx0 = s.x0 >> shift_x;
        bx1 = s.x1 >> shift_x;
        by0 = (s.y0 + oy) >> shift_y;
        by1 = (s.y1 + oy) >> shift_y;
    }
};

// A stride coprime to n near n times the golden ratio's fraction: item ->
// item * stride mod n visits every bin once, neighbours far apart.
uint32_t scatter_stride(uint32_t n) {
    if (n <= 2) return 1;
    uint32_t s = static_cast<uint32_t>(0.618034 * n);
    auto gcd = [](uint32_t a, uint32_t b) {
        while (b) {
            const uint32_t t = a % b;
            a = b;
            b = t;
        }
        return a;
    };
    while (gcd(s, n) != 1) ++s;
    return s;
}

// List every drawn splat in the bins it touches, in splat order, as long as
// the entries last: a splat in at most entries_per_splat bins always fits,
// larger ones in the room the others leave, then the big list.
void bin_splats(RenderScratch &sc, uint32_t n, const Bins &bins, uint32_t &big_count) {
    const uint32_t nb = bins.count();
    std::fill_n(sc.bin_start.begin(), nb + 1, 0u);
    uint64_t small_entries = 0;
    for (uint32_t i = 0; i < n; ++i) {
        if (sc.setups[i].kind == FanSetup::none) continue;
        int32_t bx0, bx1, by0, by1;
        bins.range(sc.splats[i], bx0, bx1, by0, by1);
        const uint64_t m = static_cast<uint64_t>(bx1 - bx0 + 1) * static_cast<uint64_t>(by1 - by0 + 1);
        if (m <= RenderScratch::entries_per_splat) small_entries += m;
    }
    uint64_t room = sc.entries.size() - small_entries;
    big_count = 0;
    // Pass 1 counts each bin's entries (shifted by one: bin_start[b + 1]);
    // a splat is binned or big by the same rule in both passes.
    auto place = [&](uint32_t i, auto &&per_bin) {
        if (sc.setups[i].kind == FanSetup::none) return;
        int32_t bx0, bx1, by0, by1;
        bins.range(sc.splats[i], bx0, bx1, by0, by1);
        const uint64_t m = static_cast<uint64_t>(bx1 - bx0 + 1) * static_cast<uint64_t>(by1 - by0 + 1);
        if (m > RenderScratch::entries_per_splat) {
            if (m > room) {
                per_bin(-1);
                return;
            }
            room -= m;
        }
        for (int32_t by = by0; by <= by1; ++by)
            for (int32_t bx = bx0; bx <= bx1; ++bx) per_bin(by * bins.nx + bx);
    };
    const uint64_t room0 = room;
    for (uint32_t i = 0; i < n; ++i)
        place(i, [&](int32_t b) {
            if (b >= 0) ++sc.bin_start[static_cast<size_t>(b) + 1];
        });
    for (uint32_t b = 0; b < nb; ++b) sc.bin_start[b + 1] += sc.bin_start[b];
    std::copy_n(sc.bin_start.begin(), nb, sc.bin_fill.begin());
    room = room0;
    for (uint32_t i = 0; i < n; ++i)
        place(i, [&](int32_t b) {
            if (b < 0) sc.big[big_count++] = i;
            else sc.entries[sc.bin_fill[static_cast<size_t>(b)]++] = i;
        });
}

// Where the tiles' rows start, for more than one worker: a band boundary at
// the row that halves the splats' area (by the row of each splat's centre),
// so that the two bands about the flame's middle hold about as much work;
// the bands at the image's default rows put the candle's splats 58% / 42%
// into its two dense bands. A pixel's value does not depend on its tile, so
// the image is the same for any offset. One worker: 0.
int32_t band_offset(const RenderScratch &sc, uint32_t workers, int32_t height, int32_t th) {
    if (workers <= 1) return 0;
    constexpr int32_t nbk = RenderScratch::row_buckets;
    double area[nbk] = {}, total = 0;
    for (uint32_t w = 0; w < workers; ++w)
        for (int32_t k = 0; k < nbk; ++k) area[k] += sc.work[w].area[k];
    for (int32_t k = 0; k < nbk; ++k) total += area[k];
    if (!(total > 0)) return 0;
    double below = 0;
    int32_t k = 0;
    while (k < nbk - 1 && below + area[k] < 0.5 * total) below += area[k++];
    // The median's row: within bucket k, where half the total is reached.
    const double frac = area[k] > 0 ? (0.5 * total - below) / area[k] : 0.5;
    const auto row = static_cast<int64_t>((k + std::clamp(frac, 0.0, 1.0)) * height / nbk);
    return static_cast<int32_t>(((th - row % th) % th + th) % th);
}

// Pixels [x0, x1] x [y0, y1], window coordinates.
struct Rect {
    int32_t x0, y0, x1, y1;
};

// Rasterise every tile and hand the part its splats cover to write(planes,
// rect, tint), which must leave the planes' rect zero (it clears what it
// reads), and the rest to clear(x0, y0, w, h): the one driver of both
// outputs. tint null: the image is the planes r, g, b; otherwise channel c is
// tint[c] times the weight plane.
template <class Write, class Clear>
void render_tiles(const Simulation &sim, const flame_camera &cam, int32_t width, int32_t height,
                  RenderScratch &sc, Write write, Clear clear) {
    const Fan fan = make_fan(sim, cam);
    // A splat per particle, at the particle's index (kind none when it is
    // not drawn): made in parallel with no compaction, in particle order.
    const uint32_t n = sim.particles().count;
    const Params &p = sim.scene().params;
    const bool replace = p[FLAME_PARAM_RENDER_ACCUMULATE] == 0.0;
    const int samples = static_cast<int>(p[FLAME_PARAM_RENDER_SAMPLES]);
    const bool kernel_allowed = sc.kernel && !replace && samples == 1;
    const TaskSystem &tasks = *sc.tasks;
    Tint tint = splat_tint(sim);
    tint.one_plane = tint.one_plane && sc.one_plane;

    const uint32_t workers = tasks.workers();
    constexpr int32_t nbk = RenderScratch::row_buckets;
    for (uint32_t w = 0; w < workers; ++w) {
        std::fill_n(sc.work[w].area, nbk, 0.0);
        sc.work[w].triangle_splats = false;
    }
    tasks.parallel_for(n, 256, [&](uint32_t b, uint32_t e, uint32_t worker) {
        double *area = sc.work[worker].area;
        for (uint32_t i = b; i < e; ++i) {
            Splat &s = sc.splats[i];
            FanSetup &f = sc.setups[i];
            f.kind = FanSetup::none;
            if (!make_splat_centre(sim, cam, i, s)) continue;
            setup_fan(cam, fan, s, width, height, kernel_allowed, f);
            if (f.kind == FanSetup::triangles && !make_splat_bounds(cam, fan, width, height, s))
                f.kind = FanSetup::none;
            if (f.kind == FanSetup::triangles) sc.work[worker].triangle_splats = true;
            if (f.kind == FanSetup::none || workers == 1) continue;
            const int64_t mid = (int64_t{s.y0} + s.y1) / 2;
            const int64_t k = std::clamp<int64_t>(mid * nbk / height, 0, nbk - 1);
            area[k] += static_cast<double>(s.x1 - s.x0 + 1) * static_cast<double>(s.y1 - s.y0 + 1);
        }
    });
    const RenderScratch::Layout lay = RenderScratch::layout_for(workers, width, height);
    const int32_t tw = lay.width, th = lay.height;
    // The planes this render may use zeroed: every worker's weight plane, and
    // its red, green and blue unless the kernel draws every splat in one tint.
    bool triangle_splats = false;
    for (uint32_t w = 0; w < workers; ++w) triangle_splats = triangle_splats || sc.work[w].triangle_splats;
    const size_t planes_used = tint.one_plane && !triangle_splats ? 1 : RenderScratch::planes_per_worker;
    const auto needed = static_cast<size_t>(sc.worker_planes(workers - 1, lay) - sc.tiles.data()) +
                        planes_used * lay.plane_floats;
    if (needed > sc.zeroed) {
        std::fill(sc.tiles.begin() + static_cast<ptrdiff_t>(sc.zeroed), sc.tiles.begin() + static_cast<ptrdiff_t>(needed), 0.0f);
        sc.zeroed = needed;
    }
    const Bins bins(width, height, tw, th, band_offset(sc, workers, height, th));
    uint32_t big_count = 0;
    bin_splats(sc, n, bins, big_count);
    sc.big_count = big_count;
    sc.band_offset = bins.oy;

    const uint64_t serial = ++sc.renders;
    for (uint32_t w = 0; w < workers; ++w) {
        sc.work[w] = RenderScratch::Work{};
        sc.terms[w].render = serial;
    }
    // The tile of rows [y0, y0 + h) (h <= th) from column x0.
    auto render_tile = [&](int32_t x0, int32_t y0, int32_t h, uint32_t bin, uint32_t worker) {
        const size_t pf = lay.plane_floats;
        float *acc = sc.worker_planes(worker, lay);
        Planes planes{acc + pf, acc + 2 * pf, acc + 3 * pf, x0, y0, std::min(tw, width - x0), h, lay.row_step};
        Tile t{acc + pf, x0, y0, planes.w, planes.h, width, height};
        t.pixel_step = 1;
        t.channel_step = static_cast<int32_t>(lay.plane_floats);
        t.row_step = lay.row_step;
        t.replace = replace;
        t.samples = samples;
        uint64_t kernel_triangles = 0, kernel_pixels = 0;
        // The bin's entries and the big list, merged in splat order.
        auto each_splat = [&](auto &&f) {
            const uint32_t *a = sc.entries.data() + sc.bin_start[bin], *a_end = sc.entries.data() + sc.bin_start[bin + 1];
            const uint32_t *g = sc.big.data(), *g_end = g + big_count;
            while (a != a_end || g != g_end) {
                const uint32_t i = (g == g_end || (a != a_end && *a < *g)) ? *a++ : *g++;
                const Splat &s = sc.splats[i];
                if (s.x1 < x0 || s.x0 >= x0 + planes.w || s.y1 < y0 || s.y0 >= y0 + planes.h) continue;
                f(i, s);
            }
        };
        // The part of the tile the splats' pixel bounds cover: only it is
        // cleared, drawn and converted (outside a splat's bounds neither
        // path changes a value: the kernel adds exact zeros there at most);
        // the rest of the tile is background.
        Rect r{x0 + planes.w, y0 + planes.h, x0 - 1, y0 - 1};
        bool triangles = false, kernels = false;  // some splat here takes that path
        each_splat([&](uint32_t i, const Splat &s) {
            triangles = triangles || sc.setups[i].kind == FanSetup::triangles;
            kernels = kernels || sc.setups[i].kind != FanSetup::triangles;
            r.x0 = std::min(r.x0, std::max(s.x0, x0));
            r.y0 = std::min(r.y0, std::max(s.y0, y0));
            r.x1 = std::max(r.x1, std::min(s.x1, x0 + planes.w - 1));
            r.y1 = std::max(r.y1, std::min(s.y1, y0 + planes.h - 1));
        });
        if (r.x1 < r.x0) {
            clear(x0, y0, planes.w, planes.h);
            return;
        }
        // The planes the tile's splats add into: the weight plane for the
        // kernel's where there is one, red, green and blue for the others.
        if (tint.one_plane && kernels) {
            planes.weight = acc;
            planes.weight_channel = tint.weight_channel;
        }
        auto row_at = [&](float *plane, int32_t y) {
            return plane + static_cast<size_t>(y - y0) * static_cast<size_t>(lay.row_step) + (r.x0 - x0);
        };
        const int32_t rw = r.x1 - r.x0 + 1;
        // The planes are all zero here: every write() (and the tinting
        // below) clears what it reads, and nothing is added outside r (the
        // kernel adds exact zeros past its splats' bounds at most), so no
        // plane needs clearing first.
        each_splat([&](uint32_t i, const Splat &s) {
            const FanSetup &f = sc.setups[i];
            if (f.kind == FanSetup::kernel || f.kind == FanSetup::kernel_far) {
                // Counted by the tile that holds the splat's first pixel.
                if (s.x0 >= x0 && s.x0 < x0 + planes.w && s.y0 >= y0 && s.y0 < y0 + planes.h) {
                    kernel_triangles += static_cast<uint64_t>(fan.triangles);
                    kernel_pixels += static_cast<uint64_t>(s.x1 - s.x0 + 1) * static_cast<uint64_t>(s.y1 - s.y0 + 1);
                }
                draw_fan_kernel(cam, fan, s, f, width, height, planes, &sc.terms[worker], i);
                return;
            }
            ClipVertex v[max_fan_triangles + 1];
            fan_vertices(cam, fan, s, v);
            for (int k = 0; k < fan.triangles; ++k) {
                const ClipVertex tri[3] = {v[0], v[1 + k], v[k + 1 < fan.triangles ? k + 2 : 1]};
                draw_triangle(tri, t);
            }
        });
        RenderScratch::Work &w = sc.work[worker];
        w.triangles += t.triangles + kernel_triangles;
        w.pixels += t.pixels + kernel_pixels;
        if (planes.weight && triangles) {
            // Both kinds: the weight plane tinted into the others.
            for (int c = 0; c < 3; ++c) {
                float *plane = c == 0 ? planes.r : c == 1 ? planes.g : planes.b;
                const float tc = tint.tint[c];
                for (int32_t y = r.y0; y <= r.y1; ++y) {
                    float *dst = row_at(plane, y);
                    const float *wt = row_at(planes.weight, y);
                    for (int32_t x = 0; x < rw; ++x) dst[x] += tc * wt[x];
                }
            }
            zero_rows(reinterpret_cast<unsigned char *>(row_at(planes.weight, r.y0)),
                      static_cast<size_t>(rw) * sizeof(float),
                      static_cast<ptrdiff_t>(lay.row_step) * static_cast<ptrdiff_t>(sizeof(float)), r.y1 - r.y0 + 1);
            write(planes, r, static_cast<const float *>(nullptr));
        } else {
            write(planes, r, planes.weight ? tint.tint : static_cast<const float *>(nullptr));
        }
        // The background around r: below, above, left, right.
        const int32_t xe = x0 + planes.w, ye = y0 + planes.h;
        if (r.y0 > y0) clear(x0, y0, planes.w, r.y0 - y0);
        if (r.y1 + 1 < ye) clear(x0, r.y1 + 1, planes.w, ye - r.y1 - 1);
        if (r.x0 > x0) clear(x0, r.y0, r.x0 - x0, r.y1 - r.y0 + 1);
        if (r.x1 + 1 < xe) clear(r.x1 + 1, r.y0, xe - r.x1 - 1, r.y1 - r.y0 + 1);
    };
    // Items visit the bins in a scattered order, so that a range of items
    // (the task system's chunk) is not one dense row of the flame and the
    // next an empty one; with more than one worker, the bins with the most
    // splats first, so that the last bins taken are small ones and the
    // workers finish together. Which worker draws a bin changes no pixel.
    const uint32_t nb = bins.count(), stride = scatter_stride(nb);
    // (Ties in the scattered order: bin_fill, done with, holds each bin's
    // place in it; std::sort, unlike stable_sort, allocates nothing.)
    uint32_t *order = sc.bin_order.data(), *place = sc.bin_fill.data();
    for (uint32_t item = 0; item < nb; ++item) {
        order[item] = static_cast<uint32_t>(uint64_t{item} * stride % nb);
        place[order[item]] = item;
    }
    if (workers > 1)
        std::sort(order, order + nb, [&](uint32_t a, uint32_t b) {
            const uint32_t na = sc.bin_start[a + 1] - sc.bin_start[a], nb_ = sc.bin_start[b + 1] - sc.bin_start[b];
            return na != nb_ ? na > nb_ : place[a] < place[b];
        });
    tasks.parallel_for(nb, 1, [&](uint32_t b, uint32_t e, uint32_t worker) {
        for (uint32_t item = b; item < e; ++item) {
            const uint32_t bin = order[item];
            const int32_t bx = static_cast<int32_t>(bin) % bins.nx, by = static_cast<int32_t>(bin) / bins.nx;
            for (int32_t ty = by * bins.gh; ty < std::min(bins.tiles_y, (by + 1) * bins.gh); ++ty) {
                const int32_t y0 = std::max(0, ty * th - bins.oy),
                              y1 = std::min(height, (ty + 1) * th - bins.oy);
                if (y1 <= y0) continue;
                for (int32_t tx = bx * bins.gw; tx < std::min(bins.tiles_x, (bx + 1) * bins.gw); ++tx)
                    render_tile(tx * tw, y0, y1 - y0, bin, worker);
            }
        }
    });
    for (uint32_t w = 0; w < workers; ++w) {
        sc.triangles += sc.work[w].triangles;
        sc.pixels += sc.work[w].pixels;
    }
}

// One row of planes to RGBA bytes: a channel clamped to [0, 1] in 8 bits, NaN
// as 0, alpha the byte of the largest (clamped) channel, which is the largest
// byte as the conversion is monotonic. Writes n pixels; reads up to 15 floats
// past them (the planes' rows have kernel_pad of slack). SSE2 is every
// x86-64's; GCC does not vectorise the clamps of the plain loop (the selects
// stay branches). The AVX-512 version does the same operations on 16 pixels,
// except that GCC fuses c * 255 + 0.5 into one rounding there (FMA is
// available in its target); test_rgba_conversion finds the same bytes as the
// formula's two roundings, rounding boundaries included.
static_assert(kernel_pad >= 15, "planes_to_rgba reads whole vectors");
void row_to_rgba_sse(const float *R, const float *G, const float *B, int32_t n, uint8_t *dst) {
    uint32_t px[RenderScratch::max_tile_width + 4];
#if defined(__SSE2__)
    const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f);
    const __m128 scale = _mm_set1_ps(255.0f), half = _mm_set1_ps(0.5f);
    for (int32_t x = 0; x < n; x += 4) {
        // max(v, 0) gives 0 for NaN (the second operand).
        const __m128 r = _mm_min_ps(_mm_max_ps(_mm_loadu_ps(R + x), zero), one);
        const __m128 g = _mm_min_ps(_mm_max_ps(_mm_loadu_ps(G + x), zero), one);
        const __m128 b = _mm_min_ps(_mm_max_ps(_mm_loadu_ps(B + x), zero), one);
        const __m128 a = _mm_max_ps(_mm_max_ps(r, g), b);
        auto to8 = [&](__m128 v) { return _mm_cvttps_epi32(_mm_add_ps(_mm_mul_ps(v, scale), half)); };
        const __m128i w = _mm_or_si128(_mm_or_si128(to8(r), _mm_slli_epi32(to8(g), 8)),
                                       _mm_or_si128(_mm_slli_epi32(to8(b), 16), _mm_slli_epi32(to8(a), 24)));
        _mm_storeu_si128(reinterpret_cast<__m128i *>(px + x), w);
    }
#else
    auto byte = [](float v) {
        const float c = v > 0.0f ? (v < 1.0f ? v : 1.0f) : 0.0f;
        return static_cast<uint32_t>(c * 255.0f + 0.5f);
    };
    for (int32_t x = 0; x < n; ++x) {
        const uint32_t r = byte(R[x]), g = byte(G[x]), b = byte(B[x]);
        px[x] = r | g << 8 | b << 16 | std::max({r, g, b}) << 24;
    }
#endif
    static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "RGBA bytes from a little-endian word");
    std::memcpy(dst, px, static_cast<size_t>(n) * 4);
}

#ifdef FLAME_RENDER_AVX512
// The masked forms throughout: GCC 12 warns of the plain ones' undefined
// pass-through operand.
#define FLAME_AVX512 __attribute__((target("avx512f"), always_inline)) inline
FLAME_AVX512 __m512 clamp01(__m512 v) {
    return _mm512_mask_min_ps(v, 0xFFFF, _mm512_mask_max_ps(v, 0xFFFF, v, _mm512_setzero_ps()),
                              _mm512_set1_ps(1.0f));
}
FLAME_AVX512 __m512i to8(__m512 v) {
    return _mm512_mask_cvttps_epi32(
        _mm512_setzero_si512(), 0xFFFF,
        _mm512_add_ps(_mm512_mul_ps(v, _mm512_set1_ps(255.0f)), _mm512_set1_ps(0.5f)));
}
// 16 pixels of clamped channels to RGBA bytes, alpha the largest channel's;
// the first min(left, 16) stored.
FLAME_AVX512 void store_rgba(__m512 r, __m512 g, __m512 b, int32_t left, uint8_t *dst) {
    const __m512 a = _mm512_mask_max_ps(r, 0xFFFF, _mm512_mask_max_ps(r, 0xFFFF, r, g), b);
    const __m512i px = _mm512_or_si512(_mm512_or_si512(to8(r), _mm512_maskz_slli_epi32(0xFFFF, to8(g), 8)),
                                       _mm512_or_si512(_mm512_maskz_slli_epi32(0xFFFF, to8(b), 16),
                                                       _mm512_maskz_slli_epi32(0xFFFF, to8(a), 24)));
    const __mmask16 in = left >= 16 ? static_cast<__mmask16>(0xFFFF) : static_cast<__mmask16>((1u << left) - 1u);
    _mm512_mask_storeu_epi32(dst, in, px);
}
#undef FLAME_AVX512
// Clear: each vector read is then zeroed (16 floats: up to 15 past n, in
// the row's slack or the part of the tile nothing was added to).
template <bool Clear>
__attribute__((target("avx512f"))) void row_to_rgba_avx512(float *R, float *G, float *B, int32_t n, uint8_t *dst) {
    const __m512 zero = _mm512_setzero_ps();
    for (int32_t x = 0; x < n; x += 16) {
        const __m512 r = _mm512_loadu_ps(R + x), g = _mm512_loadu_ps(G + x), b = _mm512_loadu_ps(B + x);
        if (Clear) {
            _mm512_storeu_ps(R + x, zero);
            _mm512_storeu_ps(G + x, zero);
            _mm512_storeu_ps(B + x, zero);
        }
        store_rgba(clamp01(r), clamp01(g), clamp01(b), n - x, dst + 4 * static_cast<size_t>(x));
    }
}
// The weight plane's row: the same operations on tint[c] * w. A >= 0: tint[A]
// is 1 and every tint in [0, 1] (splat_tint's always are), so channel A is
// clamp(w) and no other is larger (t w <= w for w >= 0; NaN and w < 0 give 0
// in every channel): alpha is its byte, and its product is not formed.
template <int A, bool Clear>
__attribute__((target("avx512f"))) void weight_rows_avx512(float *W, const float tint[3], int32_t n, uint8_t *dst) {
    const __m512 t[3] = {_mm512_set1_ps(tint[0]), _mm512_set1_ps(tint[1]), _mm512_set1_ps(tint[2])};
    for (int32_t x = 0; x < n; x += 16) {
        const __m512 w = _mm512_loadu_ps(W + x);
        if (Clear) _mm512_storeu_ps(W + x, _mm512_setzero_ps());
        __m512 c[3];
        for (int ch = 0; ch < 3; ++ch) c[ch] = clamp01(ch == A ? w : _mm512_mul_ps(w, t[ch]));
        uint8_t *to = dst + 4 * static_cast<size_t>(x);
        if (A < 0) {
            store_rgba(c[0], c[1], c[2], n - x, to);
            continue;
        }
        const __m512i b0 = to8(c[0]), b1 = to8(c[1]), b2 = to8(c[2]), ba = A == 0 ? b0 : A == 1 ? b1 : b2;
        const __m512i px = _mm512_or_si512(_mm512_or_si512(b0, _mm512_maskz_slli_epi32(0xFFFF, b1, 8)),
                                           _mm512_or_si512(_mm512_maskz_slli_epi32(0xFFFF, b2, 16),
                                                           _mm512_maskz_slli_epi32(0xFFFF, ba, 24)));
        const int32_t left = n - x;
        _mm512_mask_storeu_epi32(to, left >= 16 ? static_cast<__mmask16>(0xFFFF) : static_cast<__mmask16>((1u << left) - 1u),
                                 px);
    }
}
template <bool Clear>
void weight_to_rgba_avx512(float *W, const float tint[3], int32_t n, uint8_t *dst) {
    int a = -1;
    if (tint[0] >= 0.0f && tint[0] <= 1.0f && tint[1] >= 0.0f && tint[1] <= 1.0f && tint[2] >= 0.0f &&
        tint[2] <= 1.0f)
        a = tint[0] == 1.0f ? 0 : tint[1] == 1.0f ? 1 : tint[2] == 1.0f ? 2 : -1;
    switch (a) {
    case 0: return weight_rows_avx512<0, Clear>(W, tint, n, dst);
    case 1: return weight_rows_avx512<1, Clear>(W, tint, n, dst);
    case 2: return weight_rows_avx512<2, Clear>(W, tint, n, dst);
    default: return weight_rows_avx512<-1, Clear>(W, tint, n, dst);
    }
}
#endif

// zero_rows' loops. Compilers turn a loop of zero stores, vector ones too,
// back into a memset call (GCC's loop distribution did), so the loops hide
// their pointer's recurrence from them with an empty asm.
#if defined(__GNUC__) || defined(__clang__)
#define FLAME_OPAQUE(x) __asm__("" : "+r"(x))
#else
#define FLAME_OPAQUE(x) (void)0
#endif
void zero_rows_sse(unsigned char *p, size_t bytes, ptrdiff_t stride, int32_t rows) {
#if defined(__SSE2__)
    const __m128i z = _mm_setzero_si128();
    const size_t whole = bytes & ~size_t{15};
    for (int32_t y = 0; y < rows; ++y, p += stride) {
        for (size_t i = 0; i < whole; i += 16) {
            FLAME_OPAQUE(i);
            _mm_storeu_si128(reinterpret_cast<__m128i *>(p + i), z);
        }
        for (size_t i = whole; i < bytes; i += 4) std::memset(p + i, 0, 4);
    }
#else
    for (int32_t y = 0; y < rows; ++y, p += stride) std::memset(p, 0, bytes);
#endif
}

#ifdef FLAME_RENDER_AVX512
// Aligned stores between a masked head and tail: an image whose rows are not
// on 64-byte lines would split every unaligned store over two lines (1.4
// times the time of the memset calls).
__attribute__((target("avx512f"))) void zero_rows_avx512(unsigned char *p, size_t bytes, ptrdiff_t stride,
                                                         int32_t rows) {
    if ((reinterpret_cast<uintptr_t>(p) | static_cast<uintptr_t>(stride)) & 3u)
        return zero_rows_sse(p, bytes, stride, rows);  // words not on 4 bytes: lanes cannot mask them
    const __m512i z = _mm512_setzero_si512();
    auto lanes = [](size_t b) { return static_cast<__mmask16>((1u << (b / 4)) - 1u); };  // b < 64
    for (int32_t y = 0; y < rows; ++y, p += stride) {
        unsigned char *q = p;
        size_t n = bytes;
        const size_t head = std::min(n, static_cast<size_t>(-reinterpret_cast<uintptr_t>(q) & 63u));
        if (head) {
            _mm512_mask_storeu_epi32(q, lanes(head), z);
            q += head;
            n -= head;
        }
        for (; n >= 64; n -= 64, q += 64) {
            FLAME_OPAQUE(q);
            _mm512_store_si512(q, z);
        }
        if (n) _mm512_mask_storeu_epi32(q, lanes(n), z);
    }
}
#endif
#undef FLAME_OPAQUE
}  // namespace

namespace {

// A row of the weight plane, or of the three planes, to RGBA bytes; clear:
// the floats read are zeroed (the renderer's tiles: the planes stay zero
// between them).
void weight_row_out(float *w, const float tint[3], int32_t n, uint8_t *rgba, KernelIsa isa, bool clear) {
#ifdef FLAME_RENDER_AVX512
    if (isa == KernelIsa::avx512)
        return clear ? weight_to_rgba_avx512<true>(w, tint, n, rgba) : weight_to_rgba_avx512<false>(w, tint, n, rgba);
#else
    (void)isa;
#endif
    // Tinted into rows of three planes, then planes_to_rgba's own.
    float r[RenderScratch::max_tile_width + kernel_pad], g[RenderScratch::max_tile_width + kernel_pad],
        b[RenderScratch::max_tile_width + kernel_pad];
    for (int32_t x = 0; x < (n + 3) / 4 * 4; ++x) {  // whole vectors: the row's slack
        r[x] = tint[0] * w[x];
        g[x] = tint[1] * w[x];
        b[x] = tint[2] * w[x];
    }
    row_to_rgba_sse(r, g, b, n, rgba);
    if (clear) zero_rows_sse(reinterpret_cast<unsigned char *>(w), static_cast<size_t>(n) * sizeof(float), 0, 1);
}

void planes_row_out(float *r, float *g, float *b, int32_t n, uint8_t *rgba, KernelIsa isa, bool clear) {
#ifdef FLAME_RENDER_AVX512
    if (isa == KernelIsa::avx512)
        return clear ? row_to_rgba_avx512<true>(r, g, b, n, rgba) : row_to_rgba_avx512<false>(r, g, b, n, rgba);
#else
    (void)isa;
#endif
    row_to_rgba_sse(r, g, b, n, rgba);
    if (clear)
        for (float *p : {r, g, b})
            zero_rows_sse(reinterpret_cast<unsigned char *>(p), static_cast<size_t>(n) * sizeof(float), 0, 1);
}

}  // namespace

// (Without clearing nothing is written to the planes: the casts are safe.)
void weight_to_rgba(const float *w, const float tint[3], int32_t n, uint8_t *rgba, KernelIsa isa) {
    weight_row_out(const_cast<float *>(w), tint, n, rgba, isa, false);
}

void weight_to_rgba(const float *w, const float tint[3], int32_t n, uint8_t *rgba) {
    weight_to_rgba(w, tint, n, rgba, kernel_isa());
}

void planes_to_rgba(const float *r, const float *g, const float *b, int32_t n, uint8_t *rgba, KernelIsa isa) {
    planes_row_out(const_cast<float *>(r), const_cast<float *>(g), const_cast<float *>(b), n, rgba, isa, false);
}

void planes_to_rgba(const float *r, const float *g, const float *b, int32_t n, uint8_t *rgba) {
    planes_to_rgba(r, g, b, n, rgba, kernel_isa());
}

void zero_rows(unsigned char *p, size_t bytes, ptrdiff_t stride, int32_t rows, KernelIsa isa) {
#ifdef FLAME_RENDER_AVX512
    if (isa == KernelIsa::avx512) return zero_rows_avx512(p, bytes, stride, rows);
#else
    (void)isa;
#endif
    zero_rows_sse(p, bytes, stride, rows);
}

void zero_rows(unsigned char *p, size_t bytes, ptrdiff_t stride, int32_t rows) {
    zero_rows(p, bytes, stride, rows, kernel_isa());
}

void render_rgba(const Simulation &sim, const flame_camera &cam, uint8_t *rgba, int32_t width,
                 int32_t height, int32_t stride_bytes, RenderScratch &scratch) {
    // Window row y (bottom up) is image row height - 1 - y.
    auto row = [&](int32_t x0, int32_t y) {
        return rgba + static_cast<size_t>(height - 1 - y) * static_cast<size_t>(stride_bytes) +
               static_cast<size_t>(x0) * 4;
    };
    render_tiles(
        sim, cam, width, height, scratch,
        [&](const Planes &p, const Rect &r, const float *tint) {
            const KernelIsa isa = kernel_isa();
            for (int32_t y = r.y0; y <= r.y1; ++y) {
                const size_t at = static_cast<size_t>(y - p.y0) * static_cast<size_t>(p.row_step) +
                                  static_cast<size_t>(r.x0 - p.x0);
                if (tint) weight_row_out(p.weight + at, tint, r.x1 - r.x0 + 1, row(r.x0, y), isa, true);
                else planes_row_out(p.r + at, p.g + at, p.b + at, r.x1 - r.x0 + 1, row(r.x0, y), isa, true);
            }
        },
        [&](int32_t x0, int32_t y0, int32_t w, int32_t h) {
            zero_rows(row(x0, y0), static_cast<size_t>(w) * 4, -static_cast<ptrdiff_t>(stride_bytes), h);
        });
}

void render_float(const Simulation &sim, const flame_camera &cam, float *rgba, int32_t width,
                  int32_t height, int32_t stride_bytes, RenderScratch &scratch) {
    auto row = [&](int32_t x0, int32_t y) {
        return reinterpret_cast<float *>(reinterpret_cast<unsigned char *>(rgba) +
                                         static_cast<size_t>(height - 1 - y) * static_cast<size_t>(stride_bytes)) +
               static_cast<size_t>(x0) * 4;
    };
    render_tiles(
        sim, cam, width, height, scratch,
        [&](const Planes &p, const Rect &r, const float *tint) {
            for (int32_t y = r.y0; y <= r.y1; ++y) {
                float *dst = row(r.x0, y);
                const size_t at = static_cast<size_t>(y - p.y0) * static_cast<size_t>(p.row_step) +
                                  static_cast<size_t>(r.x0 - p.x0);
                // What is read is cleared (render_tiles' contract).
                if (tint) {
                    float *w = p.weight + at;
                    for (int32_t x = 0; x <= r.x1 - r.x0; ++x, dst += 4) {
                        for (int c = 0; c < 3; ++c) dst[c] = tint[c] * w[x];
                        dst[3] = std::max({dst[0], dst[1], dst[2]});
                        w[x] = 0.0f;
                    }
                    continue;
                }
                float *R = p.r + at, *G = p.g + at, *B = p.b + at;
                for (int32_t x = 0; x <= r.x1 - r.x0; ++x, dst += 4) {
                    dst[0] = R[x];
                    dst[1] = G[x];
                    dst[2] = B[x];
                    dst[3] = std::max({R[x], G[x], B[x]});
                    R[x] = G[x] = B[x] = 0.0f;
                }
            }
        },
        [&](int32_t x0, int32_t y0, int32_t w, int32_t h) {
            zero_rows(reinterpret_cast<unsigned char *>(row(x0, y0)), static_cast<size_t>(w) * 16,
                      -static_cast<ptrdiff_t>(stride_bytes), h);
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
