#include "splat_raster.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "camera.hpp"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define FLAME_KERNEL_AVX512 1
#include <immintrin.h>
#endif

namespace flame3d {

ClipVertex fan_vertex(const flame_camera &cam, const Fan &fan, const Splat &s, int k) {
    double e[3] = {s.e[0], s.e[1], s.e[2]};
    if (k >= 0) fan.rim_eye(s.e, k, e);
    const Vec4 q = transform(cam.proj, e[0], e[1], e[2], 1.0);
    ClipVertex v{q.x, q.y, q.z, q.w, {0.0f, 0.0f, 0.0f}};
    if (k < 0)
        for (int c = 0; c < 3; ++c) v.c[c] = s.c[c];
    return v;
}

namespace {

int64_t floor_div(int64_t a, int64_t b) { return a / b - ((a % b != 0) && (a < 0)); }
int64_t ceil_div(int64_t a, int64_t b) { return -floor_div(-a, b); }

// The splat's rim relative to its snapped centre (kernel kinds only, whose
// every vertex snaps).
void rim_offsets(const flame_camera &cam, const Fan &fan, const Splat &s, const FanSetup &f,
                 int32_t width, int32_t height, int64_t dx[], int64_t dy[]) {
    for (int k = 0; k < fan.triangles; ++k) {
        if (f.kind == FanSetup::kernel) {
            dx[k] = f.rim[k][0];
            dy[k] = f.rim[k][1];
        } else {
            int64_t x = 0, y = 0;
            snap_vertex(fan_vertex(cam, fan, s, k), width, height, x, y);
            dx[k] = x - f.cx;
            dy[k] = y - f.cy;
        }
    }
}

}  // namespace

void setup_fan(const flame_camera &cam, const Fan &fan, Splat &s, int32_t width, int32_t height,
               bool kernel_allowed, FanSetup &out) {
    out.kind = FanSetup::triangles;
    const int K = fan.triangles;
    if (!kernel_allowed || K < 3 || K > max_kernel_rim) return;
    const ClipVertex c0 = fan_vertex(cam, fan, s, -1);
    int64_t X0 = 0, Y0 = 0;
    if (!inside_clip_volume(c0) || !snap_vertex(c0, width, height, X0, Y0)) return;
    int64_t dx[max_kernel_rim], dy[max_kernel_rim];
    for (int k = 0; k < K; ++k) {
        const ClipVertex v = fan_vertex(cam, fan, s, k);
        // The fan's plane faces the camera, so w differs only by the float
        // camera's rounding; a projection whose w depends on x or y (an
        // oblique one) makes the interpolation perspective: triangles.
        if (!inside_clip_volume(v) || !(std::fabs(v.w - c0.w) <= 1e-6 * c0.w)) return;
        int64_t x = 0, y = 0;
        if (!snap_vertex(v, width, height, x, y)) return;
        dx[k] = x - X0;
        dy[k] = y - Y0;
    }
    // The snapped rim: S0 strictly inside every edge (no triangle of zero
    // area), turning one way only (convex), around S0 once (it crosses the
    // horizontal line through S0 twice).
    int64_t sign = 0;
    int crossings = 0;
    int64_t minx = 0, maxx = 0, miny = 0, maxy = 0;  // relative to S0, which they include
    for (int k = 0; k < K; ++k) {
        const int k1 = k + 1 < K ? k + 1 : 0, k2 = k1 + 1 < K ? k1 + 1 : 0;
        const int64_t ex = dx[k1] - dx[k], ey = dy[k1] - dy[k];
        const int64_t e0 = ey * dx[k] - ex * dy[k];
        if (e0 == 0) return;
        if (sign == 0) sign = e0 > 0 ? 1 : -1;
        if ((e0 > 0) != (sign > 0)) return;
        const int64_t turn = ex * (dy[k2] - dy[k1]) - ey * (dx[k2] - dx[k1]);
        if (turn * sign < 0) return;
        crossings += (dy[k] < 0) != (dy[k1] < 0);
        minx = std::min(minx, dx[k]);
        maxx = std::max(maxx, dx[k]);
        miny = std::min(miny, dy[k]);
        maxy = std::max(maxy, dy[k]);
    }
    if (crossings != 2) return;
    // The pixels whose centre lies within the fan's bounds, as the triangle
    // path's per-triangle bounds cover them together.
    const int64_t ix0 = std::max<int64_t>(0, ceil_div(X0 + minx - 128, 256));
    const int64_t ix1 = std::min<int64_t>(width - 1, floor_div(X0 + maxx - 128, 256));
    const int64_t iy0 = std::max<int64_t>(0, ceil_div(Y0 + miny - 128, 256));
    const int64_t iy1 = std::min<int64_t>(height - 1, floor_div(Y0 + maxy - 128, 256));
    if (ix0 > ix1 || iy0 > iy1) {
        out.kind = FanSetup::none;
        return;
    }
    s.x0 = static_cast<int32_t>(ix0);
    s.x1 = static_cast<int32_t>(ix1);
    s.y0 = static_cast<int32_t>(iy0);
    s.y1 = static_cast<int32_t>(iy1);
    // The guard band keeps window positions within 2^27 (1/256 pixel).
    out.cx = static_cast<int32_t>(X0);
    out.cy = static_cast<int32_t>(Y0);
    const bool small = std::max({-minx, maxx, -miny, maxy}) <= INT16_MAX;
    out.kind = small ? FanSetup::kernel : FanSetup::kernel_far;
    if (small)
        for (int k = 0; k < K; ++k) {
            out.rim[k][0] = static_cast<int16_t>(dx[k]);
            out.rim[k][1] = static_cast<int16_t>(dy[k]);
        }
}

namespace {

// One row of the pyramid: n pixels whose first centre lies ux0 pixels right
// of S0; rim edge k's ratio E_k / E_k(S0) is r[k] + a[k] * ux there. Both
// versions do the same float operations in the same order (no fused
// multiply-add), so they give the same bits.
constexpr int lanes = 16;

uint32_t row_portable(const float *a, const float *r, int K, float ux0, int32_t n, const float c[3],
                      float *R, float *G, float *B) {
    uint32_t lit = 0;
    for (int32_t xs = 0; xs < n; xs += lanes) {
        float v[lanes];
        for (int l = 0; l < lanes; ++l) v[l] = r[0] + a[0] * (static_cast<float>(xs + l) + ux0);
        for (int k = 1; k < K; ++k)
            for (int l = 0; l < lanes; ++l) {
                const float t = r[k] + a[k] * (static_cast<float>(xs + l) + ux0);
                v[l] = t < v[l] ? t : v[l];
            }
        // Lanes past the row add 0 to the slack or to pixels outside the
        // fan: no change.
        for (int l = 0; l < lanes; ++l) {
            const float x = v[l] > 0.0f && xs + l < n ? v[l] : 0.0f;
            R[xs + l] += x * c[0];
            G[xs + l] += x * c[1];
            B[xs + l] += x * c[2];
            lit += x > 0.0f;
        }
    }
    return lit;
}

#ifdef FLAME_KERNEL_AVX512
__attribute__((target("avx512f"))) uint32_t row_avx512(const float *a, const float *r, int K,
                                                        float ux0, int32_t n, const float c[3],
                                                        float *R, float *G, float *B) {
    uint32_t lit = 0;
    const __m512 iota = _mm512_setr_ps(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    const __m512 zero = _mm512_setzero_ps();
    const __m512 c0 = _mm512_set1_ps(c[0]), c1 = _mm512_set1_ps(c[1]), c2 = _mm512_set1_ps(c[2]);
    for (int32_t xs = 0; xs < n; xs += lanes) {
        const __m512 ux = _mm512_add_ps(_mm512_add_ps(iota, _mm512_set1_ps(static_cast<float>(xs))),
                                        _mm512_set1_ps(ux0));
        __m512 v = _mm512_add_ps(_mm512_set1_ps(r[0]), _mm512_mul_ps(_mm512_set1_ps(a[0]), ux));
        for (int k = 1; k < K; ++k)
            // The masked form: GCC 12 warns of the plain one's undefined
            // pass-through operand.
            v = _mm512_mask_min_ps(v, 0xFFFF, v,
                                   _mm512_add_ps(_mm512_set1_ps(r[k]),
                                                 _mm512_mul_ps(_mm512_set1_ps(a[k]), ux)));
        const int32_t left = n - xs;
        const __mmask16 in = left >= lanes ? static_cast<__mmask16>(0xFFFF)
                                           : static_cast<__mmask16>((1u << left) - 1u);
        const __mmask16 pos = _mm512_mask_cmp_ps_mask(in, v, zero, _CMP_GT_OQ);
        v = _mm512_maskz_mov_ps(pos, v);
        _mm512_mask_storeu_ps(R + xs, in, _mm512_add_ps(_mm512_maskz_loadu_ps(in, R + xs), _mm512_mul_ps(v, c0)));
        _mm512_mask_storeu_ps(G + xs, in, _mm512_add_ps(_mm512_maskz_loadu_ps(in, G + xs), _mm512_mul_ps(v, c1)));
        _mm512_mask_storeu_ps(B + xs, in, _mm512_add_ps(_mm512_maskz_loadu_ps(in, B + xs), _mm512_mul_ps(v, c2)));
        lit += static_cast<uint32_t>(__builtin_popcount(pos));
    }
    return lit;
}
#endif

using RowFn = uint32_t (*)(const float *, const float *, int, float, int32_t, const float[3],
                           float *, float *, float *);

bool cpu_has_avx512() {
#ifdef FLAME_KERNEL_AVX512
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f");
#else
    return false;
#endif
}

KernelIsa &chosen_isa() {
    static KernelIsa isa = cpu_has_avx512() ? KernelIsa::avx512 : KernelIsa::portable;
    return isa;
}

RowFn row_fn() {
#ifdef FLAME_KERNEL_AVX512
    if (chosen_isa() == KernelIsa::avx512) return row_avx512;
#endif
    return row_portable;
}

}  // namespace

KernelIsa kernel_isa() { return chosen_isa(); }

void force_kernel_isa(KernelIsa isa) {
    chosen_isa() = isa == KernelIsa::avx512 && !cpu_has_avx512() ? KernelIsa::portable : isa;
}

uint64_t draw_fan_kernel(const flame_camera &cam, const Fan &fan, const Splat &s,
                         const FanSetup &setup, int32_t width, int32_t height, const Planes &p) {
    const int32_t ix0 = std::max(s.x0, p.x0), ix1 = std::min(s.x1, p.x0 + p.w - 1);
    const int32_t iy0 = std::max(s.y0, p.y0), iy1 = std::min(s.y1, p.y0 + p.h - 1);
    if (ix0 > ix1 || iy0 > iy1) return 0;
    const int K = fan.triangles;
    int64_t dx[max_kernel_rim], dy[max_kernel_rim];
    rim_offsets(cam, fan, s, setup, width, height, dx, dy);
    // E_k(p) / E_k(S0) = 1 + a_k ux + b_k uy, (ux, uy) = p - S0 in pixels.
    float a[max_kernel_rim], b[max_kernel_rim], r[max_kernel_rim];
    for (int k = 0; k < K; ++k) {
        const int k1 = k + 1 < K ? k + 1 : 0;
        const int64_t ex = dx[k1] - dx[k], ey = dy[k1] - dy[k];
        const double e0 = static_cast<double>(ey * dx[k] - ex * dy[k]);
        a[k] = static_cast<float>(-256.0 * static_cast<double>(ey) / e0);
        b[k] = static_cast<float>(256.0 * static_cast<double>(ex) / e0);
    }
    // Pixel offsets are multiples of 1/256 well within float's exact range,
    // so ux of a pixel is the same whichever row start it is counted from.
    auto offset = [](int32_t i, int64_t c) {
        return static_cast<float>(static_cast<double>(int64_t{i} * 256 + 128 - c) / 256.0);
    };
    const RowFn row = row_fn();
    uint64_t lit = 0;
    for (int32_t iy = iy0; iy <= iy1; ++iy) {
        const float uy = offset(iy, setup.cy);
        // The row's span: where every ratio is positive, widened by a pixel
        // against rounding (pixels outside get 0 anyway).
        double lo = -INFINITY, hi = INFINITY;
        bool empty = false;
        for (int k = 0; k < K; ++k) {
            r[k] = 1.0f + b[k] * uy;
            if (a[k] > 0.0f) lo = std::max(lo, -static_cast<double>(r[k]) / a[k]);
            else if (a[k] < 0.0f) hi = std::min(hi, -static_cast<double>(r[k]) / a[k]);
            else empty = empty || r[k] <= 0.0f;
        }
        if (empty) continue;
        const double ux_ix0 = offset(ix0, setup.cx);  // exact
        const double from = std::max<double>(ix0, ix0 + std::floor(lo - ux_ix0) - 1.0);
        const double to = std::min<double>(ix1, ix0 + std::ceil(hi - ux_ix0) + 1.0);
        if (!(from <= to)) continue;
        const int32_t sx0 = static_cast<int32_t>(from), sx1 = static_cast<int32_t>(to);
        const size_t at = static_cast<size_t>(iy - p.y0) * static_cast<size_t>(p.row_step) +
                          static_cast<size_t>(sx0 - p.x0);
        lit += row(a, r, K, offset(sx0, setup.cx), sx1 - sx0 + 1, s.c, p.r + at, p.g + at, p.b + at);
    }
    return lit;
}

}  // namespace flame3d
