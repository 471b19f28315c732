// The splat kernel (src/splat_raster.hpp) against the triangle path it stands
// in for: random splats of every size, on and off screen, across tile
// borders, at the near plane, perspective and orthographic; the fallback where
// the kernel's assumptions fail; whole renders with the kernel on and off;
// the same image bit for bit on 1, 2 and 3 workers and other splits.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <random>
#include <vector>
extern "C" {
#include "check.h"
}
#include "camera.hpp"
#include "presets.hpp"
#include "rasterizer.hpp"
#include "render.hpp"
#include "simulation.hpp"
#include "splat_raster.hpp"
#include "tasks.hpp"

using namespace flame3d;

// Largest difference allowed between the kernel's pixel and the triangle
// path's, relative to the splat's brightest channel: both compute
// c * E_k(p) / E_k(S0) in float, in different orders (measured: 2.8e-7).
constexpr float kernel_tolerance = 4e-6f;

constexpr int W = 301, H = 203;  // not multiples of the tile size

static flame_camera perspective(double yaw) {
    flame_camera cam;
    const Vec3 eye{4 * std::sin(yaw), 0.3, 4 * std::cos(yaw)};
    assert_true(camera_look_at(cam, eye, {0, 0, 0}, {0, 1, 0}, 40, double(W) / H, 0.1, 100).empty());
    return cam;
}

// Orthographic: the view of perspective(yaw), a box of +-2 x +-1.35.
static flame_camera orthographic(double yaw) {
    flame_camera cam = perspective(yaw);
    const float l = -2, r = 2, b = -1.35f, t = 1.35f, n = 0.1f, f = 100;
    std::memset(cam.proj, 0, sizeof cam.proj);
    cam.proj[0] = 2 / (r - l);
    cam.proj[5] = 2 / (t - b);
    cam.proj[10] = -2 / (f - n);
    cam.proj[12] = -(r + l) / (r - l);
    cam.proj[13] = -(t + b) / (t - b);
    cam.proj[14] = -(f + n) / (f - n);
    cam.proj[15] = 1;
    return cam;
}

// A full image in the kernel's plane layout, or in the triangle path's.
struct Image {
    int32_t row_step = W + kernel_pad;
    std::vector<float> px = std::vector<float>(size_t(3) * row_step * H + kernel_pad, 0.0f);
    float at(int x, int y, int c) const { return px[size_t(c) * row_step * H + size_t(y) * row_step + x]; }
    Planes planes(int32_t x0, int32_t y0, int32_t w, int32_t h) {
        float *o = px.data() + size_t(y0) * row_step + x0;
        const size_t plane = size_t(row_step) * H;
        return Planes{o, o + plane, o + 2 * plane, x0, y0, w, h, row_step};
    }
    Tile tile() {
        Tile t{px.data(), 0, 0, W, H, W, H};
        t.pixel_step = 1;
        t.channel_step = row_step * H;
        t.row_step = row_step;
        return t;
    }
};

static void draw_triangles(const flame_camera &cam, const Fan &fan, const Splat &s, Image &img) {
    ClipVertex v[max_fan_triangles + 1];
    fan_vertices(cam, fan, s, v);
    Tile t = img.tile();
    for (int k = 0; k < fan.triangles; ++k) {
        const ClipVertex tri[3] = {v[0], v[1 + k], v[k + 1 < fan.triangles ? k + 2 : 1]};
        draw_triangle(tri, t);
    }
}

// The kernel over the image's tiles, as the renderer visits them.
constexpr int T = RenderScratch::squares.width;  // cut both ways (the bands are 512 wide)
static uint64_t draw_kernel_tiled(const flame_camera &cam, const Fan &fan, const Splat &s,
                                  const FanSetup &f, Image &img) {
    uint64_t lit = 0;
    for (int y = 0; y < H; y += T)
        for (int x = 0; x < W; x += T)
            lit += draw_fan_kernel(cam, fan, s, f, W, H, img.planes(x, y, std::min(T, W - x), std::min(T, H - y)));
    return lit;
}

static float max_diff(const Image &a, const Image &b, int *lit_a = nullptr) {
    float d = 0;
    int lit = 0;
    for (int c = 0; c < 3; ++c)
        for (int y = 0; y < H; ++y)
            for (int x = 0; x < W; ++x) {
                d = std::max(d, std::fabs(a.at(x, y, c) - b.at(x, y, c)));
                lit += c == 0 && a.at(x, y, 0) > 0;
            }
    if (lit_a) *lit_a = lit;
    return d;
}

// The setup of s for the whole image: s's bounds as make_splat gives them
// (the image), then narrowed by the setup.
static FanSetup setup_whole(const flame_camera &cam, const Fan &fan, Splat &s) {
    s.x0 = s.y0 = 0;
    s.x1 = W - 1;
    s.y1 = H - 1;
    FanSetup f;
    setup_fan(cam, fan, s, W, H, true, f);
    return f;
}

struct Tally {
    int kernel = 0, kernel_far = 0, triangles = 0, none = 0;
    float worst = 0;
};

// One splat both ways; the kernel's kind must be one the splat allows.
static void check_splat(const flame_camera &cam, const Fan &fan, Splat s, Tally &t, bool may_kernel) {
    const FanSetup f = setup_whole(cam, fan, s);
    Image tri;
    draw_triangles(cam, fan, s, tri);
    switch (f.kind) {
    case FanSetup::none: {
        ++t.none;
        Image empty;
        assert_true(max_diff(tri, empty) == 0.0f);  // truly nothing
        return;
    }
    case FanSetup::triangles: ++t.triangles; return;
    case FanSetup::kernel: ++t.kernel; break;
    case FanSetup::kernel_far: ++t.kernel_far; break;
    }
    if (!may_kernel) {
        print_error("kernel taken for a splat it must not draw: e = %g %g %g\n", s.e[0], s.e[1], s.e[2]);
        fail();
    }
    Image ker, whole;
    draw_kernel_tiled(cam, fan, s, f, ker);
    // One visit for the whole image gives the same bits as the tiles.
    draw_fan_kernel(cam, fan, s, f, W, H, whole.planes(0, 0, W, H));
    assert_true(max_diff(ker, whole) == 0.0f);
    const float peak = std::max({s.c[0], s.c[1], s.c[2]});
    const float d = max_diff(ker, tri) / peak;
    t.worst = std::max(t.worst, d);
    if (d > kernel_tolerance) {
        print_error("kernel vs triangles: %g (relative) for e = %g %g %g, radius %g\n", d, s.e[0], s.e[1],
                    s.e[2], fan.rim_x[0]);
        fail();
    }
}

static Splat splat_at(double x, double y, double z, std::mt19937 &rng) {
    std::uniform_real_distribution<float> col(0.05f, 1.5f);
    Splat s{};
    s.e[0] = x;
    s.e[1] = y;
    s.e[2] = z;
    for (float &c : s.c) c = col(rng);
    return s;
}

// Random splats, radius from 1e-4 (far below a pixel) to 3 (larger than the
// view), in and around the view, for both cameras and a few K.
static void test_random_splats(void **) {
    std::mt19937 rng(12345);
    std::uniform_real_distribution<double> u(-1, 1);
    Tally t;
    for (int cam_kind = 0; cam_kind < 2; ++cam_kind)
        for (int K : {3, 6, 10, 16}) {
            const flame_camera cam = cam_kind ? orthographic(0.4 * K) : perspective(0.4 * K);
            for (int i = 0; i < 150; ++i) {
                const double radius = std::pow(10.0, -4 + 4.5 * (0.5 + 0.5 * u(rng)));
                const Fan fan(cam, K, float(radius));
                // Depth 1 .. 12 in front of the eye; x, y up to 1.5 views out.
                const double z = -(1 + 11 * (0.5 + 0.5 * u(rng)));
                const double reach = cam_kind ? 2.0 : 0.4 * -z;
                check_splat(cam, fan, splat_at(1.2 * reach * u(rng), 0.8 * reach * u(rng), z, rng), t, true);
            }
        }
    print_message("random: kernel %d, kernel far %d, triangles %d, none %d; worst relative difference %g\n",
                  t.kernel, t.kernel_far, t.triangles, t.none, double(t.worst));
    assert_true(t.kernel > 300);
    assert_true(t.kernel_far > 0);
    assert_true(t.none > 0);
}

// Splats on tile borders and corners: the tiles' parts add up to the whole.
static void test_tile_borders(void **) {
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    const flame_camera cam = perspective(0.2f);
    Tally t;
    for (int i = 0; i < 200; ++i) {
        // Window position near x = T/2 k, y = T/2 j (tile borders at even k
        // and j), back to eye space at depth 4.
        const double X = T / 2.0 * (1 + i % 4) + 3 * u(rng), Y = T / 2.0 * (1 + (i / 4) % 3) + 3 * u(rng);
        const double z = -4, ndc_x = 2 * X / W - 1, ndc_y = 2 * Y / H - 1;
        const double x = ndc_x * -z / cam.proj[0], y = ndc_y * -z / cam.proj[5];
        const Fan fan(cam, 10, float(0.01 + 0.2 * (0.5 + 0.5 * u(rng))));
        check_splat(cam, fan, splat_at(x, y, z, rng), t, true);
    }
    print_message("tile borders: kernel %d, triangles %d; worst %g\n", t.kernel, t.triangles, double(t.worst));
    assert_true(t.kernel > 150);
}

// Where the kernel's assumptions fail, the triangle path draws.
static void test_fallbacks(void **) {
    std::mt19937 rng(3);
    const flame_camera cam = perspective(0);
    Tally t;
    // At the near plane (z = -0.1), within rounding of it: a fan is planar,
    // so it lies wholly on one side, but its vertices' clip z differ in the
    // last bits; the kernel only where none is clipped.
    Tally near;
    for (int i = 0; i < 40; ++i) {
        const Fan fan(cam, 10, 0.05f);
        check_splat(cam, fan, splat_at(0.002 * i, 0.0, -0.1 * (1 + 1e-7 * (i - 20)), rng), near, true);
    }
    print_message("near plane: kernel %d, triangles %d, none %d; worst %g\n", near.kernel + near.kernel_far, near.triangles,
                  near.none, double(near.worst));
    assert_true(near.kernel + near.kernel_far > 0 && near.triangles > 0);
    // Reaching past the guard band: a huge splat close by.
    {
        const Fan fan(cam, 10, 50.0f);
        Tally one;
        check_splat(cam, fan, splat_at(0, 0, -5, rng), one, false);
        assert_int_equal(one.triangles, 1);
    }
    // More rim vertices than the kernel takes.
    {
        const Fan fan(cam, max_kernel_rim + 1, 0.2f);
        Splat s = splat_at(0, 0, -4, rng);
        FanSetup f;
        setup_fan(cam, fan, s, W, H, true, f);
        assert_int_equal(f.kind, FanSetup::triangles);
    }
    // Not allowed by the render (replace mode, several samples).
    {
        const Fan fan(cam, 10, 0.2f);
        Splat s = splat_at(0, 0, -4, rng);
        FanSetup f;
        setup_fan(cam, fan, s, W, H, false, f);
        assert_int_equal(f.kind, FanSetup::triangles);
    }
    // A projection whose w depends on x (oblique): interpolation is
    // perspective across the fan.
    {
        flame_camera oblique = cam;
        oblique.proj[3] = 0.2f;
        const Fan fan(oblique, 10, 0.2f);
        Splat s = splat_at(0.3, 0, -4, rng);
        FanSetup f;
        setup_fan(oblique, fan, s, W, H, true, f);
        assert_int_equal(f.kind, FanSetup::triangles);
    }
    // Sub-pixel splats whose snapped rim collapses or folds: triangles or
    // nothing, never the kernel with a wrong pyramid (check_splat compares).
    for (int i = 0; i < 200; ++i) {
        const Fan fan(cam, 10, float(1e-4 * (1 + i % 20)));
        check_splat(cam, fan, splat_at(0.001 * (i % 13), 0.001 * (i % 7), -4, rng), t, true);
    }
    print_message("tiny: kernel %d, triangles %d, none %d; worst %g\n", t.kernel, t.triangles, t.none,
                  double(t.worst));
    assert_true(t.triangles > 0);
}

// The portable code against the vector code (where the CPU has it): the
// same up to the vector code's fused multiply-adds.
static void test_portable_kernel(void **) {
    const KernelIsa isa = kernel_isa();
    std::mt19937 rng(99);
    std::uniform_real_distribution<double> u(-1, 1);
    const flame_camera cam = perspective(0.7f);
    float worst = 0;
    for (int i = 0; i < 100; ++i) {
        const Fan fan(cam, 10, float(0.005 + 0.3 * (0.5 + 0.5 * u(rng))));
        Splat s = splat_at(0.8 * u(rng), 0.5 * u(rng), -4 + u(rng), rng);
        const FanSetup f = setup_whole(cam, fan, s);
        if (f.kind != FanSetup::kernel) continue;
        Image a, b;
        force_kernel_isa(KernelIsa::portable);
        draw_kernel_tiled(cam, fan, s, f, a);
        force_kernel_isa(KernelIsa::avx512);
        draw_kernel_tiled(cam, fan, s, f, b);
        worst = std::max(worst, max_diff(a, b));
    }
    force_kernel_isa(isa);
    print_message("portable vs %s: worst difference %g\n", isa == KernelIsa::avx512 ? "AVX-512" : "portable",
                  double(worst));
    assert_true(worst <= 2 * kernel_tolerance);
}

// The quadrant kernels (a vector wholly left or right of S0 sums only the
// edges whose wedges reach its side) against the kernel over every edge of
// the half: the same bits, since the minimum's edge is always in the list,
// for splats of many sizes and K, cut by tiles anywhere. Without AVX-512 both
// runs are the portable code (which has no quadrants).
static void test_quadrant_kernels(void **) {
    std::mt19937 rng(515);
    std::uniform_real_distribution<double> u(-1, 1);
    int compared = 0, lit_total = 0;
    for (int K : {6, 7, 8, 10, 12, 14, 16})
        for (int cam_kind = 0; cam_kind < 2; ++cam_kind) {
            const flame_camera cam = cam_kind ? orthographic(0.2 * K) : perspective(0.2 * K);
            for (int i = 0; i < 60; ++i) {
                const double radius = std::pow(10.0, -2.3 + 2.0 * (0.5 + 0.5 * u(rng)));
                const Fan fan(cam, K, float(radius));
                Splat s = splat_at(1.6 * u(rng), 1.0 * u(rng), -4 + u(rng), rng);
                const FanSetup f = setup_whole(cam, fan, s);
                if (f.kind != FanSetup::kernel && f.kind != FanSetup::kernel_far) continue;
                Image on, off;
                set_kernel_quadrants(true);
                draw_kernel_tiled(cam, fan, s, f, on);
                set_kernel_quadrants(false);
                draw_kernel_tiled(cam, fan, s, f, off);
                set_kernel_quadrants(true);
                int lit = 0;
                const float d = max_diff(on, off, &lit);
                if (d != 0.0f) fail_msg("quadrants differ by %g: K %d, radius %g, e = %g %g %g", double(d), K, radius, s.e[0], s.e[1], s.e[2]);
                ++compared;
                lit_total += lit;
            }
        }
    print_message("quadrant kernels vs all edges (%s): %d splats, %d lit pixels, the same bits\n",
                  kernel_isa() == KernelIsa::avx512 ? "AVX-512" : "portable code only", compared, lit_total);
    assert_true(compared > 300);
}

// setup_fan's vector code (a fan inside the clip volume, where the CPU has
// AVX-512) against its scalar loops: the same kind, centre, bounds and rim,
// bit for bit, over splats of every size and K, in and out of the view.
static void test_setup_vector_vs_scalar(void **) {
    const KernelIsa isa = kernel_isa();
    std::mt19937 rng(4242);
    std::uniform_real_distribution<double> u(-1, 1);
    int compared = 0, kernels = 0;
    for (int cam_kind = 0; cam_kind < 2; ++cam_kind)
        for (int K : {3, 5, 8, 9, 10, 16}) {
            const flame_camera cam = cam_kind ? orthographic(0.3 * K) : perspective(0.3 * K);
            for (int i = 0; i < 400; ++i) {
                const double radius = std::pow(10.0, -5 + 5 * (0.5 + 0.5 * u(rng)));
                const Fan fan(cam, K, float(radius));
                const double z = -(0.2 + 12 * (0.5 + 0.5 * u(rng)));
                const double reach = cam_kind ? 2.0 : 0.4 * -z;
                const Splat s0 = splat_at(1.3 * reach * u(rng), 0.9 * reach * u(rng), z, rng);
                Splat a = s0, b = s0;
                force_kernel_isa(KernelIsa::portable);
                const FanSetup fa = setup_whole(cam, fan, a);
                force_kernel_isa(KernelIsa::avx512);
                const FanSetup fb = setup_whole(cam, fan, b);
                force_kernel_isa(isa);
                assert_int_equal(fa.kind, fb.kind);
                ++compared;
                if (fa.kind == FanSetup::triangles) continue;
                assert_int_equal(a.x0, b.x0);
                assert_int_equal(a.x1, b.x1);
                assert_int_equal(a.y0, b.y0);
                assert_int_equal(a.y1, b.y1);
                if (fa.kind == FanSetup::none) continue;
                assert_int_equal(fa.cx, fb.cx);
                assert_int_equal(fa.cy, fb.cy);
                if (fa.kind != FanSetup::kernel) continue;
                ++kernels;
                assert_memory_equal(fa.rim, fb.rim, sizeof fa.rim);
            }
        }
    print_message("setup, %s vs scalar: %d splats, %d kernels, all equal\n",
                  isa == KernelIsa::avx512 ? "AVX-512" : "scalar (no AVX-512 here)", compared, kernels);
    assert_true(kernels > 1000);
}

// Into the weight plane (Planes::weight), both codes add the splat's colour
// channel weight_channel by the same operations as into that channel's own
// plane: the same bits; the three planes are not touched.
static void test_weight_plane_kernel(void **) {
    const KernelIsa isa = kernel_isa();
    std::mt19937 rng(31);
    std::uniform_real_distribution<double> u(-1, 1);
    int checked = 0;
    for (KernelIsa use : {KernelIsa::portable, KernelIsa::avx512}) {
        force_kernel_isa(use);
        for (int i = 0; i < 120; ++i) {
            const flame_camera cam = i % 3 ? perspective(0.2 * i) : orthographic(0.2 * i);
            const Fan fan(cam, 3 + i % 14, float(0.003 + 0.4 * (0.5 + 0.5 * u(rng))));
            Splat s = splat_at(0.8 * u(rng), 0.5 * u(rng), -4 + u(rng), rng);
            const FanSetup f = setup_whole(cam, fan, s);
            if (f.kind != FanSetup::kernel && f.kind != FanSetup::kernel_far) continue;
            const int channel = i % 3;
            Image three, one;
            std::vector<float> weight(size_t(one.row_step) * H + kernel_pad, 0.0f);
            for (int y = 0; y < H; y += T)
                for (int x = 0; x < W; x += T) {
                    const int32_t tw = std::min(T, W - x), th = std::min(T, H - y);
                    draw_fan_kernel(cam, fan, s, f, W, H, three.planes(x, y, tw, th));
                    Planes p = one.planes(x, y, tw, th);
                    p.weight = weight.data() + size_t(y) * one.row_step + x;
                    p.weight_channel = channel;
                    draw_fan_kernel(cam, fan, s, f, W, H, p);
                }
            Image empty;
            assert_true(max_diff(one, empty) == 0.0f);
            int lit = 0;
            for (int y = 0; y < H; ++y)
                for (int x = 0; x < W; ++x) {
                    const float a = weight[size_t(y) * one.row_step + x], b = three.at(x, y, channel);
                    assert_memory_equal(&a, &b, sizeof a);
                    lit += a > 0;
                }
            assert_true(lit > 0);
            ++checked;
        }
    }
    force_kernel_isa(isa);
    print_message("weight plane: %d kernel splats, each the same bits as its channel's plane\n", checked);
    assert_true(checked > 100);
}

// The setup's stored rim (snapped in vectors where the CPU has AVX-512) is
// the triangle path's snapping of the same vertices, exactly.
// zero_rows (the background and the planes' clearing): exactly the rows'
// bytes become 0, for every alignment of the first byte (AVX-512's masked
// head and tail, and the words off 4 bytes that take the SSE2 loop), up and
// down the image, on both paths.
static void test_zero_rows(void **) {
    const KernelIsa isa = kernel_isa();
    std::mt19937 rng(23);
    std::vector<unsigned char> buf(8 * 1024);
    int checked = 0;
    for (int trial = 0; trial < 400; ++trial) {
        const size_t bytes = 4 * (rng() % 160);
        const ptrdiff_t gap = static_cast<ptrdiff_t>(rng() % 80);
        const int32_t rows = 1 + static_cast<int32_t>(rng() % 5);
        const bool up = rng() % 2;
        const ptrdiff_t stride = (static_cast<ptrdiff_t>(bytes) + gap) * (up ? -1 : 1);
        const size_t first = 768 + rng() % 64;  // any byte of a line: those off 4 bytes take the fallback
        for (KernelIsa use : {KernelIsa::portable, KernelIsa::avx512}) {
            force_kernel_isa(use);
            std::fill(buf.begin(), buf.end(), 0xAB);
            unsigned char *p = buf.data() + first;
            if (up) p += static_cast<size_t>(-stride) * static_cast<size_t>(rows - 1);
            zero_rows(p, bytes, stride, rows, kernel_isa());
            for (size_t i = 0; i < buf.size(); ++i) {
                const ptrdiff_t off = static_cast<ptrdiff_t>(i) - (p - buf.data());
                bool in = false;
                for (int32_t y = 0; y < rows; ++y) {
                    const ptrdiff_t at = off - y * stride;
                    in = in || (at >= 0 && at < static_cast<ptrdiff_t>(bytes));
                }
                if (buf[i] != (in ? 0 : 0xAB)) fail_msg("byte %zu: %d (bytes %zu stride %td rows %d)", i, buf[i], bytes, stride, rows);
            }
            ++checked;
        }
    }
    force_kernel_isa(isa);
    assert_int_equal(checked, 800);
}

static void test_snapped_rim_exact(void **) {
    const KernelIsa isa = kernel_isa();
    std::mt19937 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    int checked = 0;
    for (KernelIsa use : {KernelIsa::portable, KernelIsa::avx512}) {
        force_kernel_isa(use);
        for (int i = 0; i < 400; ++i) {
            const int K = 3 + i % 14;
            const flame_camera cam = i % 3 ? perspective(0.1 * i) : orthographic(0.1 * i);
            const Fan fan(cam, K, float(0.002 + 0.3 * (0.5 + 0.5 * u(rng))));
            const double z = -(1 + 5 * (0.5 + 0.5 * u(rng)));
            Splat s = splat_at(0.5 * u(rng), 0.4 * u(rng), z, rng);
            const FanSetup f = setup_whole(cam, fan, s);
            if (f.kind != FanSetup::kernel) continue;
            ClipVertex v[max_fan_triangles + 1];
            fan_vertices(cam, fan, s, v);
            int64_t cx = 0, cy = 0;
            assert_true(snap_vertex(v[0], W, H, cx, cy));
            assert_int_equal(cx, f.cx);
            assert_int_equal(cy, f.cy);
            for (int k = 0; k < K; ++k) {
                int64_t x = 0, y = 0;
                assert_true(snap_vertex(v[1 + k], W, H, x, y));
                assert_int_equal(x - cx, f.rim[k][0]);
                assert_int_equal(y - cy, f.rim[k][1]);
            }
            ++checked;
        }
    }
    force_kernel_isa(isa);
    print_message("snapped rims: %d kernel splats, all exact\n", checked);
    assert_true(checked > 500);
}

// render_rgba's 8-bit conversion: the vector code and the portable one give
// the bytes of the formula for every kind of value (negative, NaN, infinite,
// above 1, on a rounding boundary) and every length up to a tile's row.
static void test_rgba_conversion(void **) {
    const KernelIsa isa = kernel_isa();
    std::mt19937 rng(17);
    std::uniform_real_distribution<float> u(-0.5f, 1.5f);
    const float special[] = {0.0f, -0.0f, 1.0f, -1.0f, NAN, INFINITY, -INFINITY, 0.5f / 255.0f,
                             1.5f / 255.0f, 254.5f / 255.0f, 1e-30f, 2.0f, 0.9999999f};
    constexpr int n_max = RenderScratch::max_tile_width;
    std::vector<float> planes(3 * (n_max + kernel_pad));
    float *R = planes.data(), *G = R + n_max + kernel_pad, *B = G + n_max + kernel_pad;
    auto byte = [](float v) {
        const float c = v > 0.0f ? (v < 1.0f ? v : 1.0f) : 0.0f;  // NaN: 0
        return static_cast<uint8_t>(c * 255.0f + 0.5f);
    };
    int compared = 0;
    for (int trial = 0; trial < 200; ++trial) {
        const int n = 1 + trial % n_max;
        for (float *p : {R, G, B})
            for (int x = 0; x < n_max + kernel_pad; ++x)
                p[x] = rng() % 4 == 0 ? special[rng() % (sizeof special / sizeof *special)] : u(rng);
        for (KernelIsa use : {KernelIsa::portable, KernelIsa::avx512}) {
            force_kernel_isa(use);
            std::vector<uint8_t> out(4 * n + 64, 0xAB);
            planes_to_rgba(R, G, B, n, out.data(), kernel_isa());
            for (int x = 0; x < n; ++x) {
                const uint8_t r = byte(R[x]), g = byte(G[x]), b = byte(B[x]);
                assert_int_equal(out[4 * x + 0], r);
                assert_int_equal(out[4 * x + 1], g);
                assert_int_equal(out[4 * x + 2], b);
                assert_int_equal(out[4 * x + 3], std::max({r, g, b}));
            }
            for (size_t x = 4 * static_cast<size_t>(n); x < out.size(); ++x) assert_int_equal(out[x], 0xAB);
            ++compared;
        }
    }
    // The weight plane's: channel c is the byte of tint[c] * w.
    // (Those with a 1 and all in [0, 1] take the vector code's shortcut for
    // alpha; the others its general code.)
    const float tints[][3] = {{1.0f, 0.26f / 0.6f, 0.08f / 0.6f}, {0.0f, 1.0f, 0.5f}, {0.25f, 0.125f, 1.0f},
                              {0.5f, 0.3f, 0.2f}, {1.0f, 1.5f, 0.0f}, {1.0f, 1.0f, 1.0f}};
    for (int trial = 0; trial < 300; ++trial) {
        const int n = 1 + trial % n_max;
        const float *tint = tints[trial % 6];
        for (int x = 0; x < n_max + kernel_pad; ++x)
            R[x] = rng() % 4 == 0 ? special[rng() % (sizeof special / sizeof *special)] : u(rng);
        for (KernelIsa use : {KernelIsa::portable, KernelIsa::avx512}) {
            force_kernel_isa(use);
            std::vector<uint8_t> out(4 * n + 64, 0xAB);
            weight_to_rgba(R, tint, n, out.data(), kernel_isa());
            for (int x = 0; x < n; ++x) {
                const uint8_t r = byte(tint[0] * R[x]), g = byte(tint[1] * R[x]), b = byte(tint[2] * R[x]);
                assert_int_equal(out[4 * x + 0], r);
                assert_int_equal(out[4 * x + 1], g);
                assert_int_equal(out[4 * x + 2], b);
                assert_int_equal(out[4 * x + 3], std::max({r, g, b}));
            }
            for (size_t x = 4 * static_cast<size_t>(n); x < out.size(); ++x) assert_int_equal(out[x], 0xAB);
            ++compared;
        }
    }
    force_kernel_isa(isa);
    print_message("8-bit conversion: %d rows, %s and portable code\n", compared,
                  isa == KernelIsa::avx512 ? "AVX-512" : "(no AVX-512 here)");
}

// ---- whole renders ------------------------------------------------------------

static std::unique_ptr<Simulation> stepped(const char *preset, int steps) {
    auto sim = std::make_unique<Simulation>(*preset_find(preset), 7, 4096);
    for (int i = 0; i < steps; ++i) sim->step(1.0 / 24);
    return sim;
}

static flame_camera default_cam(const Simulation &sim, double closer, double z_near) {
    const Scene &sc = sim.scene();
    const Vec3 e = sc.camera.eye, tg = sc.camera.target;
    const Vec3 eye{tg.x + closer * (e.x - tg.x), tg.y + closer * (e.y - tg.y), tg.z + closer * (e.z - tg.z)};
    flame_camera cam;
    assert_true(camera_look_at(cam, eye, tg, sc.camera.up, sc.camera.fov_y_degrees, 4.0 / 3, z_near, 100).empty());
    return cam;
}

// The kernel on and off in whole renders: a candle and a bonfire, far, close
// and with the camera inside (near-plane clipping).
static void test_render_kernel_vs_triangles(void **) {
    const int w = 320, h = 240;
    struct Case {
        const char *preset;
        double closer, z_near;
    } cases[] = {{"candle", 1, 0.1}, {"candle", 0.25, 0.01}, {"bonfire", 1, 0.1}, {"bonfire", 0.05, 0.05}};
    for (const Case &c : cases) {
        const auto simp = stepped(c.preset, 60);
        const Simulation &sim = *simp;
        const flame_camera cam = default_cam(sim, c.closer, c.z_near);
        std::vector<float> img[2];
        for (int kernel = 0; kernel < 2; ++kernel) {
            RenderScratch scratch(4096);
            scratch.kernel = kernel == 1;
            img[kernel].assign(size_t(w) * h * 4, -1.0f);
            render_float(sim, cam, img[kernel].data(), w, h, w * 16, scratch);
        }
        float worst = 0, peak = 0;
        for (size_t i = 0; i < img[0].size(); ++i) {
            worst = std::max(worst, std::fabs(img[0][i] - img[1][i]) / std::max(1.0f, img[0][i]));
            peak = std::max(peak, img[0][i]);
        }
        print_message("%s at %g: peak %g, kernel vs triangles %g (relative to max(1, value))\n", c.preset,
                      c.closer, double(peak), double(worst));
        assert_true(peak > 0.1f);
        assert_true(worst <= 1e-5f);
    }
}

// Which scenes sum one plane (Tint): the default ramp and any whose stops
// are multiples of one colour; not the gas burner's blue-to-white ramp, nor
// one that differs from a multiple by a little.
static void test_splat_tint(void **) {
    const Tint candle = splat_tint(*stepped("candle", 0));
    assert_true(candle.one_plane);
    assert_int_equal(candle.weight_channel, 0);  // C_max = (0.6, 0.26, 0.08)
    assert_true(candle.tint[0] == 1.0f && candle.tint[1] == float(0.26 / 0.6) && candle.tint[2] == float(0.08 / 0.6));
    auto with_ramp = [](std::initializer_list<ColorRamp::Stop> stops) {
        Scene sc = *preset_find("candle");
        sc.ramp.count = 0;
        for (const ColorRamp::Stop &st : stops) sc.ramp.stops[sc.ramp.count++] = st;
        return splat_tint(Simulation(sc, 1, 64));
    };
    const Tint multiple = with_ramp({{0.0, {0.0, 0.0, 0.0}}, {0.3, {0.1, 0.5, 0.25}}, {1.0, {0.2, 1.0, 0.5}}});
    assert_true(multiple.one_plane);
    assert_int_equal(multiple.weight_channel, 1);  // 0.26 * 1.0 is C_max * stop's largest
    assert_false(with_ramp({{0.0, {0.0, 0.0, 0.0}}, {0.45, {0.2, 0.5, 1.0}}, {0.7, {0.8, 1.0, 1.2}}}).one_plane);
    assert_false(with_ramp({{0.0, {0.1, 0.5, 0.25}}, {1.0, {0.2, 1.0, 0.5000001}}}).one_plane);
    assert_false(with_ramp({{0.0, {0.0, 0.0, 0.0}}}).one_plane);  // no colour: nothing to draw
}

// One plane against three in whole renders of the candle (far, close, and
// from inside it: tiles with only kernel splats, and with triangle-path ones
// too): the weight channel the same bits where only the kernel draws, every
// channel within float rounding, the 8-bit images within 1.
static void test_one_plane_vs_three(void **) {
    const int w = 320, h = 240;
    const KernelIsa isa = kernel_isa();
    for (KernelIsa use : {KernelIsa::portable, KernelIsa::avx512}) {
        for (double closer : {1.0, 0.25, 0.05}) {
            force_kernel_isa(use);
            const auto simp = stepped("candle", 60);
            const Simulation &sim = *simp;
            const Tint tint = splat_tint(sim);
            assert_true(tint.one_plane);
            const flame_camera cam = default_cam(sim, closer, 0.01);
            std::vector<float> img[2];
            std::vector<uint8_t> rgba[2];
            for (int one = 0; one < 2; ++one) {
                RenderScratch scratch(4096);
                scratch.one_plane = one == 1;
                img[one].assign(size_t(w) * h * 4, -1.0f);
                rgba[one].assign(size_t(w) * h * 4, 0xAB);
                render_float(sim, cam, img[one].data(), w, h, w * 16, scratch);
                render_rgba(sim, cam, rgba[one].data(), w, h, w * 4, scratch);
            }
            float worst = 0, peak = 0;
            int worst8 = 0;
            for (size_t i = 0; i < img[0].size(); ++i) {
                // Alpha is the largest channel, the weight channel (red) in both.
                // From inside the flame some splats take the triangle path,
                // whose sums are then added in another order.
                if (closer > 0.1 && (int(i % 4) == tint.weight_channel || (i % 4 == 3 && tint.weight_channel == 0)))
                    assert_memory_equal(&img[0][i], &img[1][i], sizeof(float));
                worst = std::max(worst, std::fabs(img[0][i] - img[1][i]) / std::max(1.0f, img[0][i]));
                peak = std::max(peak, img[0][i]);
                worst8 = std::max(worst8, std::abs(int(rgba[0][i]) - int(rgba[1][i])));
            }
            print_message("%s, candle at %g: peak %g, one plane vs three %g (relative to max(1, value)), 8-bit %d\n",
                          kernel_isa() == KernelIsa::avx512 ? "AVX-512" : "portable", closer, double(peak), double(worst),
                          worst8);
            assert_true(peak > 0.1f);
            assert_true(worst <= 1e-6f);
            assert_true(worst > 0.0f);  // the other channels' rounding: the weight plane was used
            assert_true(worst8 <= 1);
        }
    }
    force_kernel_isa(isa);
}

// A host whose enqueue runs the ranges in reverse, one item each, on worker
// numbers that cycle through all of them: another split and order entirely.
static uint32_t g_host_workers = 3;
static void *reverse_enqueue(flame_task_fn *task, uint32_t count, uint32_t, void *context, void *) {
    for (uint32_t i = count; i-- > 0;) task(i, i + 1, (count - 1 - i) % g_host_workers, context);
    return nullptr;
}
static void finish_nothing(void *, void *) {}

// The same bytes and counters for any worker count and split, and either
// tile layout: 517 x 389 has 8 bands, enough for 1 to 3 workers; the host's
// 8 workers take the 128 x 128 squares. With more than one worker the tiles'
// rows start at the splats' median row, not the image's: other tiles again.
static void test_threads_bit_identical(void **) {
    const int w = 517, h = 389;  // bins of one tile, ragged edges
    assert_int_equal(RenderScratch::layout_for(3, w, h).width, RenderScratch::bands.width);
    assert_int_equal(RenderScratch::layout_for(8, w, h).width, RenderScratch::squares.width);
    bool offsets = false;
    for (const char *preset : {"candle", "bonfire"}) {
        const auto simp = stepped(preset, 40);
        const Simulation &sim = *simp;
        const flame_camera cam = default_cam(sim, 0.7, 0.1);
        std::vector<uint8_t> ref;
        std::vector<float> ref_f;
        uint64_t ref_tri = 0, ref_px = 0;
        for (int run = 0; run < 5; ++run) {
            TaskSystem tasks;
            RenderScratch scratch(4096);
            if (run < 3) tasks.use_pool(uint32_t(run + 1));
            else {
                g_host_workers = run == 3 ? 8 : 1;
                tasks.use_host(g_host_workers, reverse_enqueue, finish_nothing, nullptr);
            }
            scratch.reserve_workers(tasks.workers());
            scratch.tasks = &tasks;
            std::vector<uint8_t> img(size_t(w * 4 + 8) * h, 0xAB);
            std::vector<float> img_f(size_t(w) * h * 4, -1.0f);
            render_rgba(sim, cam, img.data(), w, h, w * 4 + 8, scratch);
            const uint64_t tri = scratch.triangles, px = scratch.pixels;
            // One worker: the tiles' rows at the image's; more: a band
            // boundary at the splats' median row (render.cpp's band_offset).
            if (tasks.workers() == 1) assert_int_equal(scratch.band_offset, 0);
            else offsets |= scratch.band_offset != 0;
            render_float(sim, cam, img_f.data(), w, h, w * 16, scratch);
            assert_int_equal(scratch.triangles, 2 * tri);
            assert_int_equal(scratch.pixels, 2 * px);
            if (run == 0) {
                ref = img;
                ref_f = img_f;
                ref_tri = tri;
                ref_px = px;
                continue;
            }
            assert_memory_equal(img.data(), ref.data(), img.size());
            assert_memory_equal(img_f.data(), ref_f.data(), img_f.size() * sizeof(float));
            assert_int_equal(tri, ref_tri);
            assert_int_equal(px, ref_px);
        }
        print_message("%s: 1, 2, 3 pool workers (bands), hosts of 8 (squares) and 1: identical (%llu triangles, %llu pixels)\n",
                      preset, (unsigned long long)ref_tri, (unsigned long long)ref_px);
    }
    assert_true(offsets);  // the bands did move: the comparison covers that
}

// A scratch that rendered before gives the bytes and floats of a fresh one:
// the workers' caches of kernel terms (KernelTermsCache) hold one render's
// splats, and the tiles' planes are left zero by every render (the 8-bit and
// float outputs clear what they read, the tinting the weight plane). Frame
// after frame, on 1 and 2 workers, three presets, a camera so close that some
// fans are clipped (the triangle path, with the kernel's weight plane in the
// same tiles), both outputs.
static void test_scratch_reuse(void **) {
    const int w = 512, h = 384;
    int frames = 0;
    for (const char *preset : {"candle", "bonfire", "torch"})
        for (uint32_t workers : {1u, 2u}) {
            auto sim = stepped(preset, 30);
            const flame_camera cams[3] = {default_cam(*sim, 1.0, 0.1), default_cam(*sim, 0.6, 0.1),
                                          default_cam(*sim, 0.05, 0.01)};
            TaskSystem tasks;
            tasks.use_pool(workers);
            RenderScratch kept(4096);
            kept.reserve_workers(workers);
            kept.tasks = &tasks;
            std::vector<uint8_t> a(size_t(w) * h * 4), b(a.size());
            std::vector<float> af(size_t(w) * h * 4), bf(af.size());
            for (int frame = 0; frame < 9; ++frame, ++frames) {
                const flame_camera &cam = cams[frame % 3];
                render_rgba(*sim, cam, a.data(), w, h, w * 4, kept);
                render_float(*sim, cam, af.data(), w, h, w * 16, kept);
                RenderScratch fresh(4096);
                fresh.reserve_workers(workers);
                fresh.tasks = &tasks;
                render_rgba(*sim, cam, b.data(), w, h, w * 4, fresh);
                assert_memory_equal(a.data(), b.data(), a.size());
                RenderScratch fresh_f(4096);
                fresh_f.reserve_workers(workers);
                fresh_f.tasks = &tasks;
                render_float(*sim, cam, bf.data(), w, h, w * 16, fresh_f);
                assert_memory_equal(af.data(), bf.data(), af.size() * sizeof(float));
                sim->step(1.0 / 24);
            }
            assert_int_equal(kept.renders, 18);
        }
    print_message("scratch reused: %d frames, bytes and floats those of a fresh scratch\n", frames);
}

// Bins bounded whatever the image: 65536 pixels wide makes bins of several
// tiles; a scratch as small as the flame, seen from close by, runs out of
// entries and puts splats in the big list. The image is the triangle path's.
static void test_bins_bounded(void **) {
    const auto simp = stepped("bonfire", 40);
    const Simulation &sim = *simp;
    const uint32_t n = sim.particles().count;
    struct Case {
        int w, h;
        double closer;
        uint32_t capacity;
        bool big;
    } cases[] = {{65536, 72, 1, 4096, false}, {1280, 960, 0.05, n, true}};
    for (const Case &c : cases) {
        flame_camera cam;
        const CameraSpec &sp = sim.scene().camera;
        const Vec3 eye{sp.target.x + c.closer * (sp.eye.x - sp.target.x), sp.target.y + c.closer * (sp.eye.y - sp.target.y),
                       sp.target.z + c.closer * (sp.eye.z - sp.target.z)};
        assert_true(camera_look_at(cam, eye, sp.target, sp.up, sp.fov_y_degrees, double(c.w) / c.h, 0.01, 100).empty());
        // Sixteen workers (a host's, run here in turn): too few bands to
        // share, so the squares, whose splats touch more bins (the big
        // list); one worker: the bands.
        for (uint32_t workers : {16u, 1u}) {
            TaskSystem tasks;
            g_host_workers = workers;
            if (workers > 1) tasks.use_host(workers, reverse_enqueue, finish_nothing, nullptr);
            std::vector<uint8_t> img[2];
            for (int kernel = 0; kernel < 2; ++kernel) {
                RenderScratch scratch(c.capacity);
                scratch.reserve_workers(workers);
                scratch.tasks = &tasks;
                scratch.kernel = kernel == 1;
                img[kernel].assign(size_t(c.w) * c.h * 4, 0xAB);
                render_rgba(sim, cam, img[kernel].data(), c.w, c.h, c.w * 4, scratch);
                if (kernel && workers > 1) assert_true((scratch.big_count > 0) == c.big);
            }
            int worst = 0;
            size_t lit = 0;
            for (size_t i = 0; i < img[0].size(); ++i) {
                worst = std::max(worst, std::abs(int(img[0][i]) - int(img[1][i])));
                lit += img[1][i] > 0;
            }
            print_message("%dx%d, %u worker(s): lit %zu, max 8-bit difference %d\n", c.w, c.h, workers, lit, worst);
            assert_true(lit > 1000);
            assert_true(worst <= 1);
        }
    }
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_random_splats),
        cmocka_unit_test(test_tile_borders),
        cmocka_unit_test(test_fallbacks),
        cmocka_unit_test(test_portable_kernel),
        cmocka_unit_test(test_quadrant_kernels),
        cmocka_unit_test(test_setup_vector_vs_scalar),
        cmocka_unit_test(test_weight_plane_kernel),
        cmocka_unit_test(test_rgba_conversion),
        cmocka_unit_test(test_zero_rows),
        cmocka_unit_test(test_snapped_rim_exact),
        cmocka_unit_test(test_render_kernel_vs_triangles),
        cmocka_unit_test(test_splat_tint),
        cmocka_unit_test(test_one_plane_vs_three),
        cmocka_unit_test(test_threads_bit_identical),
        cmocka_unit_test(test_scratch_reuse),
        cmocka_unit_test(test_bins_bounded),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
