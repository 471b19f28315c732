#include "splat_raster.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "camera.hpp"
#include "cpu.hpp"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define FLAME_KERNEL_AVX512 1
#include <immintrin.h>
#endif

namespace flame3d {

void fan_vertices(const flame_camera &cam, const Fan &fan, const Splat &s, ClipVertex out[]) {
    const Vec4 q = transform(cam.proj, s.e[0], s.e[1], s.e[2], 1.0);
    const double c[4] = {q.x, q.y, q.z, q.w};
    out[0] = {q.x, q.y, q.z, q.w, {s.c[0], s.c[1], s.c[2]}};
    for (int k = 0; k < fan.triangles; ++k) {
        double r[4];
        fan.rim_clip(c, k, r);
        out[k + 1] = {r[0], r[1], r[2], r[3], {0.0f, 0.0f, 0.0f}};
    }
}

namespace {

int64_t floor_div(int64_t a, int64_t b) { return a / b - ((a % b != 0) && (a < 0)); }
int64_t ceil_div(int64_t a, int64_t b) { return -floor_div(-a, b); }

// The splat's rim relative to its snapped centre (kernel kinds only, whose
// every vertex snaps).
void rim_offsets(const flame_camera &cam, const Fan &fan, const Splat &s, const FanSetup &f,
                 int32_t width, int32_t height, int64_t dx[], int64_t dy[]) {
    if (f.kind == FanSetup::kernel) {
        for (int k = 0; k < fan.triangles; ++k) {
            dx[k] = f.rim[k][0];
            dy[k] = f.rim[k][1];
        }
        return;
    }
    ClipVertex v[max_kernel_rim + 1];
    fan_vertices(cam, fan, s, v);
    for (int k = 0; k < fan.triangles; ++k) {
        int64_t x = 0, y = 0;
        snap_vertex(v[k + 1], width, height, x, y);
        dx[k] = x - f.cx;
        dy[k] = y - f.cy;
    }
}

#ifdef FLAME_KERNEL_AVX512
// The shape of setup_fan's rim, as its scalar loops decide it.
struct RimShape {
    int64_t minx, maxx, miny, maxy;  // relative to S0, which they include
    int16_t rim[max_kernel_rim][2];  // the offsets in 16 bits (used where they fit), 0 past the rim
};

// The least (or largest) of 8 lanes, by masked forms (GCC 12 warns of the
// reduce intrinsics' undefined pass-through operand).
template <bool Max>
__attribute__((target("avx512f"), always_inline)) inline int64_t reduce_epi64(__m512i v) {
    for (int shift : {4, 2, 1}) {
        const __m512i idx = _mm512_setr_epi64(shift, shift + 1, shift + 2, shift + 3, shift + 4, shift + 5, shift + 6,
                                              shift + 7);
        const __m512i o = _mm512_mask_permutexvar_epi64(v, 0xFF, _mm512_and_epi64(idx, _mm512_set1_epi64(7)), v);
        v = Max ? _mm512_mask_max_epi64(v, 0xFF, v, o) : _mm512_mask_min_epi64(v, 0xFF, v, o);
    }
    return _mm_cvtsi128_si64(_mm512_maskz_extracti32x4_epi32(0xF, v, 0));
}

// setup_fan for a fan inside the clip volume (whose vertices it need not
// test), 8 vertices a vector, the offsets kept in registers: each vertex's
// clip position, 1 / w and snapped window position by the scalar code's
// operations in its order (no fused multiply-add, the same division and
// rounding), so the same integers; then the same tests of the snapped rim in
// 64-bit integers. False where the scalar code gives up (a vertex that does
// not snap, a rim not convex around S0).
__attribute__((target("avx512f,avx512dq"))) bool rim_avx512(const Fan &fan, const double c[4], double iw0,
                                                           int32_t width, int32_t height, int64_t X0, int64_t Y0,
                                                           RimShape &out) {
    const int K = fan.triangles;  // 3 .. 16
    const __m512d one = _mm512_set1_pd(1.0), half = _mm512_set1_pd(0.5), w_px = _mm512_set1_pd(width),
                  h_px = _mm512_set1_pd(height), sub = _mm512_set1_pd(256.0), big = _mm512_set1_pd(1e9),
                  nbig = _mm512_set1_pd(-1e9), zero = _mm512_setzero_pd();
    const __m512d cw = _mm512_set1_pd(c[3]), iw_c = _mm512_set1_pd(iw0);
    const __m512i unit = _mm512_set1_epi64(1), none = _mm512_setzero_si512();
    __m512i D[2][2];  // [half of the rim][x, y]: vertices 0..7, 8..15
    __mmask8 used[2];
    for (int h = 0; h < 2; ++h) {
        const int k = 8 * h;
        used[h] = static_cast<__mmask8>(K - k >= 8 ? 0xFFu : K > k ? (1u << (K - k)) - 1u : 0u);
        const __mmask8 m = used[h];
        const __m512d rx = _mm512_maskz_cvtps_pd(0xFF, _mm256_loadu_ps(fan.rim_x + k));
        const __m512d ry = _mm512_maskz_cvtps_pd(0xFF, _mm256_loadu_ps(fan.rim_y + k));
        __m512d v[4];
        for (int j : {0, 1, 3})
            v[j] = _mm512_add_pd(_mm512_add_pd(_mm512_set1_pd(c[j]), _mm512_mul_pd(rx, _mm512_set1_pd(fan.clip_right[j]))),
                                 _mm512_mul_pd(ry, _mm512_set1_pd(fan.clip_up[j])));
        // Lanes past the rim: w = 1, so that they divide by nothing odd.
        const __m512d w = _mm512_mask_mov_pd(one, m, v[3]);
        const __m512d iw = _mm512_mask_mov_pd(_mm512_div_pd(one, w), _mm512_cmp_pd_mask(w, cw, _CMP_EQ_OQ), iw_c);
        const __m512d X = _mm512_mul_pd(_mm512_mul_pd(_mm512_add_pd(_mm512_mul_pd(v[0], iw), one), half), w_px);
        const __m512d Y = _mm512_mul_pd(_mm512_mul_pd(_mm512_add_pd(_mm512_mul_pd(v[1], iw), one), half), h_px);
        const __mmask8 good = _mm512_cmp_pd_mask(w, zero, _CMP_GT_OQ) & _mm512_cmp_pd_mask(X, nbig, _CMP_GE_OQ) &
                              _mm512_cmp_pd_mask(X, big, _CMP_LE_OQ) & _mm512_cmp_pd_mask(Y, nbig, _CMP_GE_OQ) &
                              _mm512_cmp_pd_mask(Y, big, _CMP_LE_OQ);
        if ((m & ~good) != 0) return false;
        // round_half_away: truncate, then a step where the rest is half or more.
        for (int a = 0; a < 2; ++a) {
            const __m512d t = _mm512_mul_pd(a == 0 ? X : Y, sub);
            __m512i i = _mm512_maskz_cvttpd_epi64(m, t);
            const __m512d frac = _mm512_sub_pd(t, _mm512_maskz_cvtepi64_pd(0xFF, i));
            i = _mm512_mask_add_epi64(i, _mm512_cmp_pd_mask(frac, half, _CMP_GE_OQ), i, unit);
            i = _mm512_mask_sub_epi64(i, _mm512_cmp_pd_mask(frac, _mm512_set1_pd(-0.5), _CMP_LE_OQ), i, unit);
            D[h][a] = _mm512_maskz_sub_epi64(m, i, _mm512_set1_epi64(a == 0 ? X0 : Y0));
        }
    }
    // Lane k's vertices k + 1 and k + 2 (mod K), from both halves.
    const __m512i iota = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7), kk = _mm512_set1_epi64(K);
    int64_t sign = 0;
    int crossings = 0;
    __m512i lo_x = none, hi_x = none, lo_y = none, hi_y = none;
    for (int h = 0; h < 2 && used[h]; ++h) {
        const __mmask8 m = used[h];
        const __m512i k = _mm512_add_epi64(iota, _mm512_set1_epi64(8 * h));
        __m512i k1 = _mm512_add_epi64(k, unit);
        k1 = _mm512_mask_sub_epi64(k1, _mm512_cmpge_epi64_mask(k1, kk), k1, kk);
        __m512i k2 = _mm512_add_epi64(k1, unit);
        k2 = _mm512_mask_sub_epi64(k2, _mm512_cmpge_epi64_mask(k2, kk), k2, kk);
        const __m512i x = D[h][0], y = D[h][1];
        const __m512i x1 = _mm512_permutex2var_epi64(D[0][0], k1, D[1][0]);
        const __m512i y1 = _mm512_permutex2var_epi64(D[0][1], k1, D[1][1]);
        const __m512i x2 = _mm512_permutex2var_epi64(D[0][0], k2, D[1][0]);
        const __m512i y2 = _mm512_permutex2var_epi64(D[0][1], k2, D[1][1]);
        const __m512i ex = _mm512_sub_epi64(x1, x), ey = _mm512_sub_epi64(y1, y);
        const __m512i e0 = _mm512_sub_epi64(_mm512_mullo_epi64(ey, x), _mm512_mullo_epi64(ex, y));
        const __m512i turn = _mm512_sub_epi64(_mm512_mullo_epi64(ex, _mm512_sub_epi64(y2, y1)),
                                              _mm512_mullo_epi64(ey, _mm512_sub_epi64(x2, x1)));
        const __mmask8 pos = _mm512_cmpgt_epi64_mask(e0, none), neg = _mm512_cmplt_epi64_mask(e0, none);
        if (sign == 0) sign = (pos & 1) ? 1 : (neg & 1) ? -1 : 0;
        if (sign == 0) return false;  // e0 == 0 at vertex 0
        // Every e0 of the sign of vertex 0's; every turn of that sign or 0.
        if ((m & (sign > 0 ? pos : neg)) != m) return false;
        const __mmask8 against = sign > 0 ? _mm512_cmplt_epi64_mask(turn, none) : _mm512_cmpgt_epi64_mask(turn, none);
        if ((m & against) != 0) return false;
        crossings += __builtin_popcount(
            static_cast<unsigned>(m & (_mm512_cmplt_epi64_mask(y, none) ^ _mm512_cmplt_epi64_mask(y1, none))));
        // Lanes past the rim hold 0, as S0 does.
        lo_x = _mm512_mask_min_epi64(lo_x, 0xFF, lo_x, x);
        hi_x = _mm512_mask_max_epi64(hi_x, 0xFF, hi_x, x);
        lo_y = _mm512_mask_min_epi64(lo_y, 0xFF, lo_y, y);
        hi_y = _mm512_mask_max_epi64(hi_y, 0xFF, hi_y, y);
    }
    if (crossings != 2) return false;
    out.minx = reduce_epi64<false>(lo_x);
    out.maxx = reduce_epi64<true>(hi_x);
    out.miny = reduce_epi64<false>(lo_y);
    out.maxy = reduce_epi64<true>(hi_y);
    // x0 y0 x1 y1 ...: each half's 8 offsets to 16 bits, interleaved.
    for (int h = 0; h < 2; ++h) {
        const __m128i x = _mm512_maskz_cvtepi64_epi16(0xFF, D[h][0]), y = _mm512_maskz_cvtepi64_epi16(0xFF, D[h][1]);
        _mm_storeu_si128(reinterpret_cast<__m128i *>(&out.rim[8 * h][0]), _mm_unpacklo_epi16(x, y));
        _mm_storeu_si128(reinterpret_cast<__m128i *>(&out.rim[8 * h + 4][0]), _mm_unpackhi_epi16(x, y));
    }
    return true;
}
#endif

}  // namespace

void setup_fan(const flame_camera &cam, const Fan &fan, Splat &s, int32_t width, int32_t height,
               bool kernel_allowed, FanSetup &out) {
    out.kind = FanSetup::triangles;
    const int K = fan.triangles;
    if (!kernel_allowed || K < 3 || K > max_kernel_rim) return;
    const Vec4 q = transform(cam.proj, s.e[0], s.e[1], s.e[2], 1.0);
    const ClipVertex c0{q.x, q.y, q.z, q.w, {0.0f, 0.0f, 0.0f}};
    const double c[4] = {q.x, q.y, q.z, q.w};
    int64_t X0 = 0, Y0 = 0;
    const double iw0 = 1.0 / c0.w;
    if (!inside_clip_volume(c0) || !snap_vertex(c0, iw0, width, height, X0, Y0)) return;
    // Every rim vertex lies within fan.clip_reach of the centre: a centre
    // that far inside every plane (with room for rounding) has its whole fan
    // inside, and the fan's w differs by at most the reach of w. Otherwise
    // each vertex is tested as draw_triangle would.
    const double *d = fan.clip_reach, g = clip_guard;
    auto room = [](double side, double reach, double scale) { return side - reach > 1e-9 * (scale + reach); };
    const bool all_inside =
        room(c[2] + c[3], d[2] + d[3], std::fabs(c[2]) + std::fabs(c[3])) &&
        room(c[3] - c[2], d[2] + d[3], std::fabs(c[2]) + std::fabs(c[3])) &&
        room(c[0] + g * c[3], d[0] + g * d[3], std::fabs(c[0]) + g * std::fabs(c[3])) &&
        room(g * c[3] - c[0], d[0] + g * d[3], std::fabs(c[0]) + g * std::fabs(c[3])) &&
        room(c[1] + g * c[3], d[1] + g * d[3], std::fabs(c[1]) + g * std::fabs(c[3])) &&
        room(g * c[3] - c[1], d[1] + g * d[3], std::fabs(c[1]) + g * std::fabs(c[3])) &&
        d[3] * (1 + 1e-9) <= 1e-6 * c[3];
    int64_t dx[max_kernel_rim], dy[max_kernel_rim];
    int64_t minx = 0, maxx = 0, miny = 0, maxy = 0;  // relative to S0, which they include
#ifdef FLAME_KERNEL_AVX512
    RimShape shape;
    const bool vector = all_inside && kernel_isa() == KernelIsa::avx512 && cpu_avx512dq();
    if (vector) {
        if (!rim_avx512(fan, c, iw0, width, height, X0, Y0, shape)) return;
        minx = shape.minx;
        maxx = shape.maxx;
        miny = shape.miny;
        maxy = shape.maxy;
    } else
#endif
    {
        for (int k = 0; k < K; ++k) {
            double r[4];
            fan.rim_clip(c, k, r);
            const ClipVertex v{r[0], r[1], r[2], r[3], {0.0f, 0.0f, 0.0f}};
            // The fan's plane faces the camera, so w differs only by the float
            // camera's rounding; a projection whose w depends on x or y (an
            // oblique one) makes the interpolation perspective: triangles.
            if (!all_inside && (!inside_clip_volume(v) || !(std::fabs(v.w - c0.w) <= 1e-6 * c0.w))) return;
            int64_t x = 0, y = 0;
            // The same 1 / w as snap_vertex's own when w is the centre's.
            if (!snap_vertex(v, v.w == c0.w ? iw0 : 1.0 / v.w, width, height, x, y)) return;
            dx[k] = x - X0;
            dy[k] = y - Y0;
        }
        // The snapped rim: S0 strictly inside every edge (no triangle of zero
        // area), turning one way only (convex), around S0 once (it crosses the
        // horizontal line through S0 twice).
        int64_t sign = 0;
        int crossings = 0;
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
    }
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
#ifdef FLAME_KERNEL_AVX512
    if (small && vector) std::memcpy(out.rim, shape.rim, sizeof out.rim);
    else
#endif
    if (small)
        for (int k = 0; k < max_kernel_rim; ++k) {  // all of it: the vector code loads it whole
            out.rim[k][0] = static_cast<int16_t>(k < K ? dx[k] : 0);
            out.rim[k][1] = static_cast<int16_t>(k < K ? dy[k] : 0);
        }
}

namespace {

constexpr int lanes = 16;

// A kernel splat's pyramid over its pixel rectangle in one tile: rim edge k's
// ratio E_k(p) / E_k(S0) is 1 + a_k ux + b_k uy, (ux, uy) = p - S0 in pixels.
// For the portable code, a row's span (where every ratio is positive) is
// bounded on the left by the edges with a_k > 0 at ux = -(1 + b_k uy) / a_k
// = lp + lq uy, on the right by those with a_k < 0 (rp, rq); unused lanes
// bound nothing. Pixel offsets are multiples of 1/256 well within float's
// exact range, so a pixel's ux and uy are exact, whichever tile it is reached
// from.
using Edges = KernelEdges;
struct Pyramid {
    // The edges a row needs: a pixel lies in the wedge between two spokes and
    // takes that wedge's rim edge's ratio, and a wedge reaches above S0 only
    // if one of its spokes does. So the rows above S0 need only the edges of
    // those wedges (about half), the rows below likewise; a row through S0
    // takes them all.
    // Where the lists are: own, or a worker's cache entry.
    KernelTerms own;
    const KernelTerms *terms;
    const Edges &row_edges(float uy) const {
        return uy < 0.0f ? terms->below : uy > 0.0f ? terms->above : terms->through;
    }
    float lp[lanes], lq[lanes], rp[lanes], rq[lanes];  // the portable code's span bounds
    int32_t ix0, ix1, iy0, iy1;
    float ux0, uy0;  // at pixel (ix0, iy0)
    float c[3];
    int channels;      // 3, or 1: c[0] into R alone (Planes::weight)
    float *R, *G, *B;  // pixel (ix0, iy0) in the planes
    size_t row_step;
    bool quadrants;  // the vector code may take the quadrant kernels
};

// The row's span, relative to ix0; false when empty.
inline bool row_span(const Pyramid &py, float uy, int32_t &from, int32_t &to) {
    float lo = -INFINITY, hi = INFINITY;
    for (int l = 0; l < lanes; ++l) {
        lo = std::max(lo, py.lp[l] + py.lq[l] * uy);
        hi = std::min(hi, py.rp[l] + py.rq[l] * uy);
    }
    // Widened by a pixel against rounding (pixels outside get 0 anyway).
    const float f = std::max(0.0f, std::floor(lo - py.ux0) - 1.0f);
    const float t = std::min(static_cast<float>(py.ix1 - py.ix0), std::ceil(hi - py.ux0) + 1.0f);
    if (!(f <= t)) return false;
    from = static_cast<int32_t>(f);
    to = static_cast<int32_t>(t);
    return true;
}

// The vector version fuses each ratio's multiply-add and the sum into the plane, the
// portable one rounds twice: they may differ in the last bits (test_splat_raster compares
// them), each the same for any thread count.
uint64_t pyramid_portable(const Pyramid &py) {
    uint64_t written = 0;
    float r[lanes];
    for (int32_t y = 0; y <= py.iy1 - py.iy0; ++y) {
        const float uy = static_cast<float>(y) + py.uy0;
        // A row of one vector needs no span: the pixels outside get 0.
        int32_t from = 0, to = py.ix1 - py.ix0;
        if (to >= lanes && !row_span(py, uy, from, to)) continue;
        const Edges &E = py.row_edges(uy);
        for (int k = 0; k < E.n; ++k) r[k] = 1.0f + E.b[k] * uy;
        const size_t at = static_cast<size_t>(y) * py.row_step + static_cast<size_t>(from);
        float *R = py.R + at, *G = py.G + at, *B = py.B + at;
        const int32_t n = to - from + 1;
        written += static_cast<uint64_t>(n);
        for (int32_t xs = 0; xs < n; xs += lanes) {
            float ux[lanes], v[lanes];
            for (int l = 0; l < lanes; ++l) {
                ux[l] = static_cast<float>(from + xs + l) + py.ux0;
                v[l] = r[0] + E.a[0] * ux[l];
            }
            for (int k = 1; k < E.n; ++k)
                for (int l = 0; l < lanes; ++l) {
                    const float t = r[k] + E.a[k] * ux[l];
                    v[l] = t < v[l] ? t : v[l];
                }
            // Lanes past the span add 0 (to the slack after the row, or to
            // pixels outside the fan): no change.
            for (int l = 0; l < lanes; ++l) {
                const float x = v[l] > 0.0f && xs + l < n ? v[l] : 0.0f;
                R[xs + l] += x * py.c[0];
                if (py.channels == 1) continue;
                G[xs + l] += x * py.c[1];
                B[xs + l] += x * py.c[2];
            }
        }
    }
    return written;
}

#ifdef FLAME_KERNEL_AVX512
// The masked forms throughout: GCC 12 warns of the plain ones' undefined
// pass-through operand.
__attribute__((target("avx512f"), always_inline)) inline __m512 min16(__m512 a, __m512 b) {
    return _mm512_mask_min_ps(a, 0xFFFF, a, b);
}
__attribute__((target("avx512f"), always_inline)) inline __m512 max16(__m512 a, __m512 b) {
    return _mm512_mask_max_ps(a, 0xFFFF, a, b);
}
// One vector of a row: edges [First, First + Count) of the row's ratios
// r_k = 1 + b_k uy (Rk) at the pixel offsets ux, added into the planes.
template <int First, int Count, int Channels>
__attribute__((target("avx512f"), always_inline)) inline void pyramid_vector(const __m512 A[], const __m512 Rk[],
                                                                            __m512 ux, __m512 c0, __m512 c1,
                                                                            __m512 c2, float *R, float *G, float *B) {
    __m512 m[Count];
#pragma GCC unroll 16
    for (int k = 0; k < Count; ++k) m[k] = _mm512_fmadd_ps(A[First + k], ux, Rk[First + k]);
#pragma GCC unroll 4
    for (int width = 1; width < Count; width *= 2)
#pragma GCC unroll 16
        for (int k = 0; k + width < Count; k += 2 * width) m[k] = min16(m[k], m[k + width]);
    const __m512 x = max16(m[0], _mm512_setzero_ps());
    _mm512_storeu_ps(R, _mm512_fmadd_ps(x, c0, _mm512_loadu_ps(R)));
    if (Channels == 1) return;
    _mm512_storeu_ps(G, _mm512_fmadd_ps(x, c1, _mm512_loadu_ps(G)));
    _mm512_storeu_ps(B, _mm512_fmadd_ps(x, c2, _mm512_loadu_ps(B)));
}

// Rows [y0, y0 + ny) of a pyramid (relative to its first), all with the same
// N edges, each in `vectors` whole vectors from the pyramid's first column.
// No spans: a pixel outside the fan has a ratio below 0, so it gets 0 and
// adding it changes nothing (only a pixel centre within rounding of the rim
// may get a tiny value instead, as it did inside the old spans:
// test_splat_raster bounds the kernel against the triangle path; a centre
// beyond the pixel bounds is at least 1/256 pixel outside the rim's bounding
// box, its ratio clearly negative). The
// vectors past the pixel bounds stay within the row and its slack. A
// row's count is then the same for every row of the splat: no branch on it
// is mispredicted, no access masked. N fixed, so the edges stay in registers
// across the rows and no loop over them branches; a row's ratios
// 1 + a_k ux + b_k uy start from r_k = 1 + b_k uy; the minima in a tree (min
// is exact, so any order gives the same value). With Q < N (pyramid_quads),
// each row's first `left` vectors, wholly left of S0, take only edges [0, Q),
// the next `mid` all N and the last `right`, wholly right of S0, [N - Q, N)
// (Q = Edges::q): the same minimum where the list holds the edge that gives
// it, which it does (Edges::q), and the same counts every row. Returns the
// pixels evaluated.
template <int N, int Q, int Channels>
__attribute__((target("avx512f"))) uint64_t pyramid_run(const Edges &E, const Pyramid &py, int32_t y0, int32_t ny,
                                                      int32_t left, int32_t mid, int32_t right) {
    const __m512 iota = _mm512_setr_ps(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    const __m512 one = _mm512_set1_ps(1.0f);
    const __m512 ux0 = _mm512_add_ps(iota, _mm512_set1_ps(py.ux0)), step = _mm512_set1_ps(static_cast<float>(lanes));
    const __m512 c0 = _mm512_set1_ps(py.c[0]), c1 = _mm512_set1_ps(py.c[1]), c2 = _mm512_set1_ps(py.c[2]);
    __m512 A[N], Bk[N];
#pragma GCC unroll 16
    for (int k = 0; k < N; ++k) {
        A[k] = _mm512_set1_ps(E.a[k]);
        Bk[k] = _mm512_set1_ps(E.b[k]);
    }
    const int32_t vectors = left + mid + right;
    for (int32_t j = 0; j < ny; ++j) {
        const __m512 vy = _mm512_set1_ps(static_cast<float>(y0 + j) + py.uy0);
        __m512 Rk[N];
#pragma GCC unroll 16
        for (int k = 0; k < N; ++k) Rk[k] = _mm512_fmadd_ps(Bk[k], vy, one);
        const size_t at = static_cast<size_t>(y0 + j) * py.row_step;
        float *R = py.R + at, *G = py.G + at, *B = py.B + at;
        __m512 ux = ux0;  // pixel offsets up to 2^16: exact in float, added or not
        // (No lambda for the step: it would not have the target attribute.)
#define FLAME_NEXT_VECTOR ux = _mm512_add_ps(ux, step), R += lanes, G += lanes, B += lanes
        if (Q == N) {
            for (int32_t v = 0; v < vectors; ++v, FLAME_NEXT_VECTOR)
                pyramid_vector<0, N, Channels>(A, Rk, ux, c0, c1, c2, R, G, B);
            continue;
        }
        for (int32_t v = 0; v < left; ++v, FLAME_NEXT_VECTOR)
            pyramid_vector<0, Q, Channels>(A, Rk, ux, c0, c1, c2, R, G, B);
        for (int32_t v = 0; v < mid; ++v, FLAME_NEXT_VECTOR)
            pyramid_vector<0, N, Channels>(A, Rk, ux, c0, c1, c2, R, G, B);
        for (int32_t v = 0; v < right; ++v, FLAME_NEXT_VECTOR)
            pyramid_vector<N - Q, Q, Channels>(A, Rk, ux, c0, c1, c2, R, G, B);
#undef FLAME_NEXT_VECTOR
    }
    return static_cast<uint64_t>(ny) * static_cast<uint64_t>(vectors) * lanes;
}
template <int N, int Channels>
__attribute__((target("avx512f"))) uint64_t pyramid_rows(const Edges &E, const Pyramid &py, int32_t y0,
                                                       int32_t ny, int32_t vectors) {
    return pyramid_run<N, N, Channels>(E, py, y0, ny, 0, vectors, 0);
}
template <int N, int Q, int Channels>
__attribute__((target("avx512f"))) uint64_t pyramid_quads(const Edges &E, const Pyramid &py, int32_t y0,
                                                        int32_t ny, int32_t left, int32_t mid, int32_t right) {
    return pyramid_run<N, Q, Channels>(E, py, y0, ny, left, mid, right);
}
using PyramidRows = uint64_t (*)(const Edges &, const Pyramid &, int32_t, int32_t, int32_t);
// By channel count (1 or 3) and edge count: lists hold 3 to 16 edges (Edges::n).
template <int C>
constexpr PyramidRows pyramid_rows_for[lanes + 1] = {
    nullptr,              nullptr,              nullptr,              pyramid_rows<3, C>,
    pyramid_rows<4, C>,   pyramid_rows<5, C>,   pyramid_rows<6, C>,   pyramid_rows<7, C>,
    pyramid_rows<8, C>,   pyramid_rows<9, C>,   pyramid_rows<10, C>,  pyramid_rows<11, C>,
    pyramid_rows<12, C>,  pyramid_rows<13, C>,  pyramid_rows<14, C>,  pyramid_rows<15, C>,
    pyramid_rows<16, C>};

// The quadrant kernels for lists of 4 to max_quad_edges edges (the paper's
// K = 10 gives halves of 5 or 6, quadrants of 3 or 4), Q from 2 to N - 1.
constexpr int max_quad_edges = 8;
using PyramidQuads = uint64_t (*)(const Edges &, const Pyramid &, int32_t, int32_t, int32_t, int32_t, int32_t);
template <int N, int Q, int C>
constexpr PyramidQuads quad_entry = Q >= 2 && Q < N ? pyramid_quads<N, (Q >= 2 && Q < N ? Q : 2), C> : nullptr;
template <int N, int C>
constexpr PyramidQuads quads_of[max_quad_edges] = {nullptr,           nullptr,           quad_entry<N, 2, C>,
                                                   quad_entry<N, 3, C>, quad_entry<N, 4, C>, quad_entry<N, 5, C>,
                                                   quad_entry<N, 6, C>, quad_entry<N, 7, C>};
template <int C>
PyramidQuads quads_for(int n, int q) {
    switch (n) {
    case 4: return quads_of<4, C>[q];
    case 5: return quads_of<5, C>[q];
    case 6: return quads_of<6, C>[q];
    case 7: return quads_of<7, C>[q];
    case 8: return quads_of<8, C>[q];
    default: return nullptr;
    }
}

// The rows in runs of the same edge list: below S0, through it, above it (uy
// = y + uy0 grows with the row y, exactly: multiples of 1/256 far within
// float's range).
__attribute__((target("avx512f"))) uint64_t pyramid_avx512(const Pyramid &py) {
    const PyramidRows *rows_for = py.channels == 1 ? pyramid_rows_for<1> : pyramid_rows_for<3>;
    const int32_t rows = py.iy1 - py.iy0 + 1, vectors = (py.ix1 - py.ix0 + lanes) / lanes;
    // Rows y < -uy0 are below S0.
    const int32_t below = static_cast<int32_t>(std::min(std::max(std::ceil(-py.uy0), 0.0f), static_cast<float>(rows)));
    const int32_t through = below < rows && static_cast<float>(below) + py.uy0 == 0.0f ? 1 : 0;
    // Vector v's lanes are ux = ux0 + 16 v + l: wholly left of S0 (ux < 0 in
    // every lane) for v < left, wholly right (ux > 0) from v = vectors -
    // right (exact: multiples of 1/256).
    const float vx = static_cast<float>(vectors);
    const int32_t left = static_cast<int32_t>(std::min(std::max(std::ceil((-py.ux0 - 15.0f) / 16.0f), 0.0f), vx));
    const int32_t first_right =
        std::max(left, static_cast<int32_t>(std::min(std::max(std::floor(-py.ux0 / 16.0f) + 1.0f, 0.0f), vx)));
    const int32_t right = vectors - first_right, mid = first_right - left;
    auto run = [&](const Edges &E, int32_t y0, int32_t ny) {
        if (E.q && left + right > 0 && py.quadrants)
            if (const PyramidQuads f = py.channels == 1 ? quads_for<1>(E.n, E.q) : quads_for<3>(E.n, E.q))
                return f(E, py, y0, ny, left, mid, right);
        return rows_for[E.n](E, py, y0, ny, vectors);
    };
    uint64_t written = 0;
    const KernelTerms &t = *py.terms;
    if (below > 0) written += run(t.below, 0, below);
    if (through) written += rows_for[t.through.n](t.through, py, below, 1, vectors);
    if (below + through < rows) written += run(t.above, below + through, rows - below - through);
    return written;
}
#endif

// The edges' ratios and span bounds from their terms (draw_fan_kernel):
// a = -256 ey / e0, b = 256 ex / e0 in pixels; a left bound where a > 0, a
// right one where a < 0, at ux = -1/a - (b/a) uy. Both versions round alike.
void edges_portable(const float ex[], const float ey[], const float e0[], uint32_t below,
                    uint32_t above, Pyramid &py) {
    KernelTerms &t = py.own;
    t.below.n = t.above.n = 0;
    t.below.q = t.above.q = 0;  // the quadrants are the vector code's
    for (int l = 0; l < lanes; ++l) {
        const float inv = 1.0f / e0[l];
        const float a = -256.0f * ey[l] * inv, b = 256.0f * ex[l] * inv;
        const float ia = 1.0f / a, nb_ia = -b * ia;
        t.through.a[l] = a;
        t.through.b[l] = b;
        py.lp[l] = a > 0.0f ? -ia : -INFINITY;
        py.lq[l] = a > 0.0f ? nb_ia : 0.0f;
        py.rp[l] = a < 0.0f ? -ia : INFINITY;
        py.rq[l] = a < 0.0f ? nb_ia : 0.0f;
        if (below >> l & 1) {
            t.below.a[t.below.n] = a;
            t.below.b[t.below.n++] = b;
        }
        if (above >> l & 1) {
            t.above.a[t.above.n] = a;
            t.above.b[t.above.n++] = b;
        }
    }
}

#ifdef FLAME_KERNEL_AVX512
// A half's edge list for the quadrant kernels (Edges::q): h the half's edges
// (bit k: edge k, from rim vertex k to k + 1), left and right those of them
// with a spoke left (dx < 0) or right (dx > 0) of S0. An edge's wedge, the
// cone between its two spokes (under 180 degrees: S0 is strictly inside the
// convex rim), meets the half's open left quadrant only if one spoke is left
// of S0 and one on the half's side: so `left` holds every edge a pixel there
// can take (and maybe more). The half's edges are consecutive around the
// rim, from `start`; in that order (or reversed) the left ones come first and
// the right ones last. q = 0 where no quadrant list would be shorter than the
// half or no kernel takes it.
struct QuadOrder {
    int q = 0, start = 0;
    bool reversed = false;
};
QuadOrder quadrant_order(uint32_t h, uint32_t left, uint32_t right, int K) {
    QuadOrder o;
    const int n = __builtin_popcount(h);
    if (n < 4 || n > max_quad_edges) return o;
    const uint32_t all = (1u << K) - 1u;
    const uint32_t start = h & ~(((h << 1) | (h >> (K - 1))) & all);  // edge k in h, edge k - 1 not
    if (__builtin_popcount(start) != 1) return o;
    const int s = __builtin_ctz(start);
    // Bit i: the half's i-th edge from start.
    auto rotated = [&](uint32_t m) { return ((m >> s) | (m << (K - s))) & all; };
    const uint32_t l = rotated(left), r = rotated(right);
    const int lmin = l ? __builtin_ctz(l) : n, lmax = l ? 31 - __builtin_clz(l) : -1;
    const int rmin = r ? __builtin_ctz(r) : n, rmax = r ? 31 - __builtin_clz(r) : -1;
    const int q_forward = std::max(lmax + 1, n - rmin), q_reversed = std::max(n - lmin, rmax + 1);
    o.reversed = q_reversed < q_forward;
    const int q = std::max(2, o.reversed ? q_reversed : q_forward);
    if (q >= n) return o;
    o.q = q;
    o.start = s;
    return o;
}

// below, above: the edges with a spoke below or above S0; left, right: with
// a spoke left or right of it (quadrant_order).
__attribute__((target("avx512f"))) void edges_avx512(const float ex[], const float ey[],
                                                      const float e0[], uint32_t below,
                                                      uint32_t above, uint32_t left, uint32_t right, int K,
                                                      KernelTerms &t) {
    const __m512 one = _mm512_set1_ps(1.0f);
    const __m512 inv = _mm512_div_ps(one, _mm512_load_ps(e0));
    const __m512 a = _mm512_mul_ps(_mm512_mul_ps(_mm512_set1_ps(-256.0f), _mm512_load_ps(ey)), inv);
    const __m512 b = _mm512_mul_ps(_mm512_mul_ps(_mm512_set1_ps(256.0f), _mm512_load_ps(ex)), inv);
    _mm512_storeu_ps(t.through.a, a);
    _mm512_storeu_ps(t.through.b, b);
    for (int half = 0; half < 2; ++half) {
        const uint32_t h = half ? above : below;
        Edges &E = half ? t.above : t.below;
        E.n = __builtin_popcount(h);
        const QuadOrder o = quadrant_order(h, h & left, h & right, K);
        E.q = o.q;
        if (E.q) {
            // Entry i: edge start + i, or start + n - 1 - i, modulo K (the
            // entries past n, unused, any edge).
            const __m512i iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
            __m512i order = o.reversed ? _mm512_sub_epi32(_mm512_set1_epi32(o.start + E.n - 1), iota)
                                       : _mm512_add_epi32(iota, _mm512_set1_epi32(o.start));
            const __m512i k = _mm512_set1_epi32(K);
            order = _mm512_mask_sub_epi32(order, _mm512_cmpge_epi32_mask(order, k), order, k);
            order = _mm512_mask_add_epi32(order, _mm512_cmplt_epi32_mask(order, _mm512_setzero_si512()), order, k);
            _mm512_storeu_ps(E.a, _mm512_mask_permutexvar_ps(_mm512_setzero_ps(), 0xFFFF, order, a));
            _mm512_storeu_ps(E.b, _mm512_mask_permutexvar_ps(_mm512_setzero_ps(), 0xFFFF, order, b));
        } else {
            const __mmask16 m = static_cast<__mmask16>(h);
            _mm512_storeu_ps(E.a, _mm512_maskz_compress_ps(m, a));
            _mm512_storeu_ps(E.b, _mm512_maskz_compress_ps(m, b));
        }
    }
}
#endif

#ifdef FLAME_KERNEL_AVX512
// The same terms as draw_fan_kernel's loop, from a kernel splat's stored rim
// in vectors: the offsets fit 16 bits, so the products fit 32 and are exact
// in double; each term rounds to float once, as there.
// Lane moves and conversions in their masked forms: GCC 12 warns of the
// plain ones' undefined pass-through operand.
#define FLAME_AVX512 __attribute__((target("avx512f"), always_inline)) inline
FLAME_AVX512 __m256i low(__m512i v) { return _mm512_mask_extracti64x4_epi64(_mm256_setzero_si256(), 0xFF, v, 0); }
FLAME_AVX512 __m256i high(__m512i v) { return _mm512_mask_extracti64x4_epi64(_mm256_setzero_si256(), 0xFF, v, 1); }
FLAME_AVX512 __m512d to_pd(__m256i v) { return _mm512_mask_cvtepi32_pd(_mm512_setzero_pd(), 0xFF, v); }
FLAME_AVX512 __m256 to_ps(__m512d v) { return _mm512_mask_cvtpd_ps(_mm256_setzero_ps(), 0xFF, v); }
FLAME_AVX512 __m512 to_ps(__m512i v) { return _mm512_mask_cvtepi32_ps(_mm512_setzero_ps(), 0xFFFF, v); }
FLAME_AVX512 __m512i permute(__m512i idx, __m512i v) {
    return _mm512_mask_permutexvar_epi32(_mm512_setzero_si512(), 0xFFFF, idx, v);
}
#undef FLAME_AVX512

__attribute__((target("avx512f"))) void terms_avx512(const FanSetup &f, int K, KernelTerms &t) {
    const __m512i pairs = _mm512_loadu_si512(f.rim);  // x0 y0 x1 y1 ... (16-bit)
    const __m512i z = _mm512_setzero_si512();
    const __m512i lo = _mm512_mask_cvtepi16_epi32(z, 0xFFFF, low(pairs));
    const __m512i hi = _mm512_mask_cvtepi16_epi32(z, 0xFFFF, high(pairs));
    const __m512i even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    const __m512i dx = _mm512_permutex2var_epi32(lo, even, hi);
    const __m512i dy = _mm512_permutex2var_epi32(lo, _mm512_add_epi32(even, _mm512_set1_epi32(1)), hi);
    // Lane k takes vertex k + 1, lane K - 1 vertex 0.
    const __m512i iota = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
    const __mmask16 used = static_cast<__mmask16>((1u << K) - 1u);
    const __mmask16 last = static_cast<__mmask16>(1u << (K - 1));
    const __m512i next = _mm512_mask_mov_epi32(_mm512_add_epi32(iota, _mm512_set1_epi32(1)), last,
                                               _mm512_setzero_si512());
    const __m512i dx1 = permute(next, dx), dy1 = permute(next, dy);
    const __m512i ex = _mm512_maskz_sub_epi32(used, dx1, dx), ey = _mm512_maskz_sub_epi32(used, dy1, dy);
    const __m512d p0 = _mm512_mul_pd(to_pd(low(ey)), to_pd(low(dx)));
    const __m512d q0 = _mm512_mul_pd(to_pd(low(ex)), to_pd(low(dy)));
    const __m512d p1 = _mm512_mul_pd(to_pd(high(ey)), to_pd(high(dx)));
    const __m512d q1 = _mm512_mul_pd(to_pd(high(ex)), to_pd(high(dy)));
    alignas(64) float fex[lanes], fey[lanes], fe0[lanes];
    _mm256_store_ps(fe0, to_ps(_mm512_sub_pd(p0, q0)));
    _mm256_store_ps(fe0 + 8, to_ps(_mm512_sub_pd(p1, q1)));
    __m512 e0 = _mm512_load_ps(fe0);
    e0 = _mm512_mask_mov_ps(_mm512_set1_ps(1.0f), used, e0);
    _mm512_store_ps(fex, to_ps(ex));
    _mm512_store_ps(fey, to_ps(ey));
    _mm512_store_ps(fe0, e0);
    const uint32_t below = used & (_mm512_cmplt_epi32_mask(dy, z) | _mm512_cmplt_epi32_mask(dy1, z));
    const uint32_t above = used & (_mm512_cmpgt_epi32_mask(dy, z) | _mm512_cmpgt_epi32_mask(dy1, z));
    const uint32_t left = used & (_mm512_cmplt_epi32_mask(dx, z) | _mm512_cmplt_epi32_mask(dx1, z));
    const uint32_t right = used & (_mm512_cmpgt_epi32_mask(dx, z) | _mm512_cmpgt_epi32_mask(dx1, z));
    edges_avx512(fex, fey, fe0, below, above, left, right, K, t);
}
#endif

// The process's choice (the CPU's, or a test's force_kernel_isa): atomic,
// since flames on other threads read it while a test may set it.
std::atomic<KernelIsa> &isa_in_use() {
    static std::atomic<KernelIsa> isa{cpu_avx512f() ? KernelIsa::avx512 : KernelIsa::portable};
    return isa;
}

KernelIsa chosen_isa() { return isa_in_use().load(std::memory_order_relaxed); }

std::atomic<bool> quadrants_on{true};

}  // namespace

KernelIsa kernel_isa() { return chosen_isa(); }

void set_kernel_quadrants(bool on) { quadrants_on.store(on, std::memory_order_relaxed); }

void force_kernel_isa(KernelIsa isa) {
    isa_in_use().store(isa == KernelIsa::avx512 && !cpu_avx512f() ? KernelIsa::portable : isa,
                       std::memory_order_relaxed);
}

namespace {
uint64_t pyramid_from(const FanSetup &setup, const Splat &s, const Planes &p, Pyramid &py);
}  // namespace

uint64_t draw_fan_kernel(const flame_camera &cam, const Fan &fan, const Splat &s,
                         const FanSetup &setup, int32_t width, int32_t height, const Planes &p,
                         KernelTermsCache *cache, uint32_t index) {
    Pyramid py;
    py.ix0 = std::max(s.x0, p.x0);
    py.ix1 = std::min(s.x1, p.x0 + p.w - 1);
    py.iy0 = std::max(s.y0, p.y0);
    py.iy1 = std::min(s.y1, p.y0 + p.h - 1);
    if (py.ix0 > py.ix1 || py.iy0 > py.iy1) return 0;
#ifdef FLAME_KERNEL_AVX512
    // The vector code starts at a multiple of 16 columns from the tile's
    // first, which is one of the image's (the renderer keeps its rows 64-byte
    // aligned: no access splits a cache line). So a pixel is in the same
    // vector in any tile, and the quadrant kernels (which depend on where its
    // vector lies) give it the same value whatever the tiles: the renderer's
    // tile size may change with its workers. (Starting at the bounds where
    // that saves a vector was no faster: unaligned accesses split lines.)
    if (chosen_isa() == KernelIsa::avx512) py.ix0 = p.x0 + ((py.ix0 - p.x0) & ~(lanes - 1));
#endif
    const int K = fan.triangles;
    // The vector code's terms are the lists alone (the portable code's span
    // bounds are not cached): from the worker's cache, or made into it.
    KernelTerms *t = &py.own;
    if (cache && chosen_isa() == KernelIsa::avx512) {
        KernelTermsCache::Entry &slot = cache->entries[index % KernelTermsCache::size];
        t = &slot.terms;
        py.terms = t;
        if (slot.render == cache->render && slot.index == index) return pyramid_from(setup, s, p, py);
        slot.render = cache->render;
        slot.index = index;
    }
    py.terms = t;
    t->through.n = K;
    t->through.q = 0;
#ifdef FLAME_KERNEL_AVX512
    if (chosen_isa() == KernelIsa::avx512 && setup.kind == FanSetup::kernel) {
        terms_avx512(setup, K, *t);
    } else
#endif
    {
        int64_t dx[max_kernel_rim], dy[max_kernel_rim];
        rim_offsets(cam, fan, s, setup, width, height, dx, dy);
        // Each rim edge's terms exactly in integers, then in float; the
        // ratios and span bounds from them in 16 lanes at once (lanes past
        // K bound nothing).
        alignas(64) float ex[lanes], ey[lanes], e0[lanes];
        uint32_t below = 0, above = 0, left = 0, right = 0;
        for (int k = 0; k < lanes; ++k) {
            if (k >= K) {
                ex[k] = ey[k] = 0.0f;
                e0[k] = 1.0f;
                continue;
            }
            const int k1 = k + 1 < K ? k + 1 : 0;
            const int64_t x = dx[k1] - dx[k], y = dy[k1] - dy[k];
            ex[k] = static_cast<float>(x);
            ey[k] = static_cast<float>(y);
            e0[k] = static_cast<float>(y * dx[k] - x * dy[k]);
            below |= uint32_t{dy[k] < 0 || dy[k1] < 0} << k;
            above |= uint32_t{dy[k] > 0 || dy[k1] > 0} << k;
            left |= uint32_t{dx[k] < 0 || dx[k1] < 0} << k;
            right |= uint32_t{dx[k] > 0 || dx[k1] > 0} << k;
        }
#ifdef FLAME_KERNEL_AVX512
        if (chosen_isa() == KernelIsa::avx512) edges_avx512(ex, ey, e0, below, above, left, right, K, *t);
        else
#endif
            edges_portable(ex, ey, e0, below, above, py);  // into py.own, with the span bounds
    }
    for (Edges *e : {&t->below, &t->above})
        for (; e->n < 3; ++e->n) {
            e->a[e->n] = e->a[0];
            e->b[e->n] = e->b[0];
        }
    return pyramid_from(setup, s, p, py);
}

namespace {

// The rest of draw_fan_kernel, once the pyramid has its bounds and edges.
uint64_t pyramid_from(const FanSetup &setup, const Splat &s, const Planes &p, Pyramid &py) {
    auto offset = [](int32_t i, int64_t c) {
        return static_cast<float>(static_cast<double>(int64_t{i} * 256 + 128 - c) / 256.0);
    };
    py.ux0 = offset(py.ix0, setup.cx);
    py.uy0 = offset(py.iy0, setup.cy);
    const size_t at = static_cast<size_t>(py.iy0 - p.y0) * static_cast<size_t>(p.row_step) +
                      static_cast<size_t>(py.ix0 - p.x0);
    if (p.weight) {
        py.channels = 1;
        py.c[0] = s.c[p.weight_channel];
        py.c[1] = py.c[2] = 0.0f;
        py.R = p.weight + at;
        py.G = py.B = py.R;  // not written
    } else {
        py.channels = 3;
        for (int c = 0; c < 3; ++c) py.c[c] = s.c[c];
        py.R = p.r + at;
        py.G = p.g + at;
        py.B = p.b + at;
    }
    py.row_step = static_cast<size_t>(p.row_step);
    py.quadrants = quadrants_on.load(std::memory_order_relaxed);
#ifdef FLAME_KERNEL_AVX512
    if (chosen_isa() == KernelIsa::avx512) return pyramid_avx512(py);
#endif
    return pyramid_portable(py);
}

}  // namespace

}  // namespace flame3d
