// The AVX-512 kernel: 16 targets a vector, up to four vectors sharing each
// broadcast source (register blocking), 1/|d| by rsqrt14 and one Newton step
// (relative error ~1e-7). The functions carry target attributes rather than
// the file a -mavx512f flag, so every build (TSan, fuzz, ASan) compiles the
// same code and the library still runs where AVX-512 is missing. Nothing
// from a header is instantiated here: an inline function emitted with
// AVX-512 code could be the copy the linker keeps for everyone.
#include "interaction_kernel.hpp"

#include "cpu.hpp"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

#define FLAME_AVX512 __attribute__((target("avx512f")))

namespace flame3d {
namespace {

// Adds scale a (the sums carry a factor -2 or -1, see below) to o[0 .. 16),
// lanes of `mask` only.
FLAME_AVX512 inline void add_to_double(__m512 a, __mmask16 mask, double *o, double scale) {
    const __m512d half = _mm512_set1_pd(scale);
    // The maskz forms: the plain ones trip GCC 12's -Wmaybe-uninitialized.
    const __m512d ad = _mm512_castps_pd(a);
    const __m512d lo =
        _mm512_maskz_cvtps_pd(0xff, _mm256_castpd_ps(_mm512_maskz_extractf64x4_pd(0xf, ad, 0)));
    const __m512d hi =
        _mm512_maskz_cvtps_pd(0xff, _mm256_castpd_ps(_mm512_maskz_extractf64x4_pd(0xf, ad, 1)));
    const auto m_lo = static_cast<__mmask8>(mask & 0xff);
    const auto m_hi = static_cast<__mmask8>(mask >> 8);
    _mm512_mask_storeu_pd(o, m_lo, _mm512_fmadd_pd(lo, half, _mm512_maskz_loadu_pd(m_lo, o)));
    _mm512_mask_storeu_pd(o + 8, m_hi, _mm512_fmadd_pd(hi, half, _mm512_maskz_loadu_pd(m_hi, o + 8)));
}

// V vectors of targets from b, the last one's lanes in `last`, against every
// source. Each lane sums w (s - t) r (3 - d2 r^2) = -2 w (t - s) / |t - s|:
// the Newton step without its factor 0.5, which add_to_double applies; Fast,
// w (s - t) r with r = rsqrt14(d2) = -w (t - s) / |t - s| to 2^-14.
template <int V, bool Weighted, bool Split, bool Fast>
FLAME_AVX512 inline void tile(const FloatPoints &t, uint32_t b, __mmask16 last,
                              const FloatPoints &s, float eps2, double *ox, double *oy,
                              double *oz) {
    __m512 x[V], y[V], z[V], xl[V], yl[V], zl[V];
    for (int v = 0; v < V; ++v) {
        const __mmask16 m = v == V - 1 ? last : static_cast<__mmask16>(0xffff);
        const uint32_t o = b + 16 * static_cast<uint32_t>(v);
        x[v] = _mm512_maskz_loadu_ps(m, t.x + o);
        y[v] = _mm512_maskz_loadu_ps(m, t.y + o);
        z[v] = _mm512_maskz_loadu_ps(m, t.z + o);
        if (Split) {
            xl[v] = _mm512_maskz_loadu_ps(m, t.xl + o);
            yl[v] = _mm512_maskz_loadu_ps(m, t.yl + o);
            zl[v] = _mm512_maskz_loadu_ps(m, t.zl + o);
        }
    }
    const __m512 three = _mm512_set1_ps(3.0f), e2 = _mm512_set1_ps(eps2);
    for (uint32_t b0 = 0; b0 < s.n; b0 += source_block) {
        const uint32_t b1 = s.n - b0 < source_block ? s.n : b0 + source_block;
        __m512 ax[V], ay[V], az[V];
        for (int v = 0; v < V; ++v) ax[v] = ay[v] = az[v] = _mm512_setzero_ps();
        for (uint32_t m = b0; m < b1; ++m) {
            const __m512 px = _mm512_set1_ps(s.x[m]), py = _mm512_set1_ps(s.y[m]),
                         pz = _mm512_set1_ps(s.z[m]);
            const __m512 pxl = Split ? _mm512_set1_ps(s.xl[m]) : three,
                         pyl = Split ? _mm512_set1_ps(s.yl[m]) : three,
                         pzl = Split ? _mm512_set1_ps(s.zl[m]) : three;
            const __m512 w = Weighted ? _mm512_set1_ps(s.w[m]) : three;
            for (int v = 0; v < V; ++v) {
                __m512 dx = _mm512_sub_ps(px, x[v]), dy = _mm512_sub_ps(py, y[v]),
                       dz = _mm512_sub_ps(pz, z[v]);
                if (Split) {
                    dx = _mm512_add_ps(dx, _mm512_sub_ps(pxl, xl[v]));
                    dy = _mm512_add_ps(dy, _mm512_sub_ps(pyl, yl[v]));
                    dz = _mm512_add_ps(dz, _mm512_sub_ps(pzl, zl[v]));
                }
                const __m512 d2 =
                    _mm512_fmadd_ps(dz, dz, _mm512_fmadd_ps(dy, dy, _mm512_mul_ps(dx, dx)));
                // Itself and coincident pairs: r = 0, so they add nothing.
                const __mmask16 keep = _mm512_cmp_ps_mask(d2, e2, _CMP_GT_OQ);
                const __m512 r = _mm512_maskz_rsqrt14_ps(keep, d2);
                const __m512 wr = Weighted ? _mm512_mul_ps(r, w) : r;
                const __m512 g =
                    Fast ? wr : _mm512_mul_ps(wr, _mm512_fnmadd_ps(d2, _mm512_mul_ps(r, r), three));
                ax[v] = _mm512_fmadd_ps(dx, g, ax[v]);
                ay[v] = _mm512_fmadd_ps(dy, g, ay[v]);
                az[v] = _mm512_fmadd_ps(dz, g, az[v]);
            }
        }
        for (int v = 0; v < V; ++v) {
            const __mmask16 m = v == V - 1 ? last : static_cast<__mmask16>(0xffff);
            const uint32_t o = b + 16 * static_cast<uint32_t>(v);
            const double scale = Fast ? -1.0 : -0.5;
            add_to_double(ax[v], m, ox + o, scale);
            add_to_double(ay[v], m, oy + o, scale);
            add_to_double(az[v], m, oz + o, scale);
        }
    }
}

template <bool Weighted, bool Split, bool Fast>
FLAME_AVX512 void sum_all(const FloatPoints &t, const FloatPoints &s, float eps2, double *ox,
                          double *oy, double *oz) {
    uint32_t b = 0;
    for (; t.n - b >= 64; b += 64) tile<4, Weighted, Split, Fast>(t, b, 0xffff, s, eps2, ox, oy, oz);
    const uint32_t left = t.n - b;
    if (left == 0) return;
    const auto last = static_cast<__mmask16>(left % 16 == 0 ? 0xffffu : (1u << (left % 16)) - 1);
    switch ((left + 15) / 16) {
    case 1: tile<1, Weighted, Split, Fast>(t, b, last, s, eps2, ox, oy, oz); break;
    case 2: tile<2, Weighted, Split, Fast>(t, b, last, s, eps2, ox, oy, oz); break;
    case 3: tile<3, Weighted, Split, Fast>(t, b, last, s, eps2, ox, oy, oz); break;
    default: tile<4, Weighted, Split, Fast>(t, b, last, s, eps2, ox, oy, oz); break;
    }
}
template <bool Fast>
FLAME_AVX512 void sum_any(const FloatPoints &t, const FloatPoints &s, float eps2, double *ox,
                          double *oy, double *oz) {
    if (s.w && s.xl)
        sum_all<true, true, Fast>(t, s, eps2, ox, oy, oz);
    else if (s.w)
        sum_all<true, false, Fast>(t, s, eps2, ox, oy, oz);
    else if (s.xl)
        sum_all<false, true, Fast>(t, s, eps2, ox, oy, oz);
    else
        sum_all<false, false, Fast>(t, s, eps2, ox, oy, oz);
}

// a's 16 lanes in double, folded to 8 (lane i + lane i + 8).
FLAME_AVX512 inline __m512d fold(__m512 a) {
    const __m512d ad = _mm512_castps_pd(a);
    const __m512d lo =
        _mm512_maskz_cvtps_pd(0xff, _mm256_castpd_ps(_mm512_maskz_extractf64x4_pd(0xf, ad, 0)));
    const __m512d hi =
        _mm512_maskz_cvtps_pd(0xff, _mm256_castpd_ps(_mm512_maskz_extractf64x4_pd(0xf, ad, 1)));
    return _mm512_add_pd(lo, hi);
}

// Lane i of the result: the sum of x_i's lanes, by pairs, in one fixed
// order (a transposing tree: 21 instructions for 8 sums, not 8 reductions).
// The maskz forms, as in add_to_double.
FLAME_AVX512 inline __m512d pairs(__m512d a, __m512d b) {
    return _mm512_add_pd(_mm512_maskz_unpacklo_pd(0xff, a, b), _mm512_maskz_unpackhi_pd(0xff, a, b));
}
FLAME_AVX512 inline __m512d quads(__m512d a, __m512d b) {
    // 128-bit chunks 0, 2 of each plus chunks 1, 3 of each.
    return _mm512_add_pd(_mm512_maskz_shuffle_f64x2(0xff, a, b, 0x88),
                         _mm512_maskz_shuffle_f64x2(0xff, a, b, 0xdd));
}
FLAME_AVX512 inline __m512d sums8(__m512 x0, __m512 x1, __m512 x2, __m512 x3, __m512 x4,
                                  __m512 x5, __m512 x6, __m512 x7) {
    return quads(quads(pairs(fold(x0), fold(x1)), pairs(fold(x2), fold(x3))),
                 quads(pairs(fold(x4), fold(x5)), pairs(fold(x6), fold(x7))));
}

// The third order's 22 sums of a block of n sources (k = w g^3 h and
// m' = g r0 from expansion_all's first pass), added to acc in double:
// p = k / 8, s = k m' m' / 32, u = k m' m' m' m' / 128 (LocalExpansion's
// order). A pass of its own: its sums and expansion_all's would not fit the
// registers together.
FLAME_AVX512 void third_sums(const float *k_, const float *mx_, const float *my_, const float *mz_,
                             uint32_t n, double acc[24]) {
    __m512 p, s00, s01, s02, s11, s12, s22, u0, u1, u2, u3, u4, u5, u6, u7, u8, u9, u10, u11, u12,
        u13, u14;
    p = s00 = s01 = s02 = s11 = s12 = s22 = u0 = u1 = u2 = u3 = u4 = u5 = u6 = u7 = u8 = u9 =
        u10 = u11 = u12 = u13 = u14 = _mm512_setzero_ps();
    for (uint32_t o = 0; o < n; o += 16) {
        const __m512 k = _mm512_load_ps(k_ + o), mx = _mm512_load_ps(mx_ + o),
                     my = _mm512_load_ps(my_ + o), mz = _mm512_load_ps(mz_ + o);
        p = _mm512_add_ps(p, k);
        const __m512 kx = _mm512_mul_ps(k, mx), ky = _mm512_mul_ps(k, my), kz = _mm512_mul_ps(k, mz);
        // k m' m' (s's order) and m' m' (b's), then u = (k m' m') (m' m').
        const __m512 kxx = _mm512_mul_ps(kx, mx), kxy = _mm512_mul_ps(kx, my),
                     kxz = _mm512_mul_ps(kx, mz), kyy = _mm512_mul_ps(ky, my),
                     kyz = _mm512_mul_ps(ky, mz), kzz = _mm512_mul_ps(kz, mz);
        s00 = _mm512_add_ps(s00, kxx);
        s01 = _mm512_add_ps(s01, kxy);
        s02 = _mm512_add_ps(s02, kxz);
        s11 = _mm512_add_ps(s11, kyy);
        s12 = _mm512_add_ps(s12, kyz);
        s22 = _mm512_add_ps(s22, kzz);
        const __m512 yy = _mm512_mul_ps(my, my), yz = _mm512_mul_ps(my, mz), zz = _mm512_mul_ps(mz, mz);
        u0 = _mm512_fmadd_ps(kxx, _mm512_mul_ps(mx, mx), u0);
        u1 = _mm512_fmadd_ps(kxx, _mm512_mul_ps(mx, my), u1);
        u2 = _mm512_fmadd_ps(kxx, _mm512_mul_ps(mx, mz), u2);
        u3 = _mm512_fmadd_ps(kxx, yy, u3);
        u4 = _mm512_fmadd_ps(kxx, yz, u4);
        u5 = _mm512_fmadd_ps(kxx, zz, u5);
        u6 = _mm512_fmadd_ps(kxy, yy, u6);
        u7 = _mm512_fmadd_ps(kxy, yz, u7);
        u8 = _mm512_fmadd_ps(kxy, zz, u8);
        u9 = _mm512_fmadd_ps(kxz, zz, u9);
        u10 = _mm512_fmadd_ps(kyy, yy, u10);
        u11 = _mm512_fmadd_ps(kyy, yz, u11);
        u12 = _mm512_fmadd_ps(kyy, zz, u12);
        u13 = _mm512_fmadd_ps(kyz, zz, u13);
        u14 = _mm512_fmadd_ps(kzz, zz, u14);
    }
    const __m512 zero = _mm512_setzero_ps();
    const __m512d first = _mm512_setr_pd(0.125, 0.03125, 0.03125, 0.03125, 0.03125, 0.03125,
                                         0.03125, 0.0078125),
                  rest = _mm512_set1_pd(0.0078125);
    _mm512_storeu_pd(acc, _mm512_fmadd_pd(sums8(p, s00, s01, s02, s11, s12, s22, u0), first,
                                          _mm512_loadu_pd(acc)));
    _mm512_storeu_pd(acc + 8, _mm512_fmadd_pd(sums8(u1, u2, u3, u4, u5, u6, u7, u8), rest,
                                              _mm512_loadu_pd(acc + 8)));
    _mm512_storeu_pd(acc + 16, _mm512_fmadd_pd(sums8(u9, u10, u11, u12, u13, u14, zero, zero), rest,
                                               _mm512_loadu_pd(acc + 16)));
}

// expansion_add, 16 sources a vector. One source's chain (r0, R^2, rsqrt,
// Newton, products, sums) is ~55 cycles long, and the 23 sums in registers
// leave none for a second source in flight: so each block is two passes,
// r0, w g and g^2 for all its sources into a buffer in L1 (independent
// iterations), then the sums from it (short chains): 25% faster. With
// g = 2 / R (the Newton step without its 0.5), m = g^2 r0, wn = w g r0 and
// b = wn m (j <= k): f = wn, a = w g, b, v = w g m and t = b m are 2, 2, 8,
// 8 and 32 times the sums, scaled back exactly in double; the fewest
// multiplies, which bound the second pass. The sums are named vectors (an
// array of them stayed in memory, stored every iteration). Each block's
// lanes go into e as 23 doubles in its order; with h > 0 the first pass
// also keeps k and m' for the third order's sums (third_sums, a third pass).
template <bool Weighted, bool Split>
FLAME_AVX512 void expansion_all(const FloatPoints &s, const float c[3], float eps2,
                                LocalExpansion &e) {
    double acc[24] = {e.f[0], e.f[1], e.f[2], e.a,    e.b[0], e.b[1], e.b[2], e.b[3],
                      e.b[4], e.b[5], e.v[0], e.v[1], e.v[2], e.t[0], e.t[1], e.t[2],
                      e.t[3], e.t[4], e.t[5], e.t[6], e.t[7], e.t[8], e.t[9], 0.0};
    const __m512d scale0 = _mm512_setr_pd(0.5, 0.5, 0.5, 0.5, 0.125, 0.125, 0.125, 0.125),
                  scale1 = _mm512_setr_pd(0.125, 0.125, 0.125, 0.125, 0.125, 0.03125, 0.03125,
                                          0.03125),
                  scale2 = _mm512_set1_pd(0.03125);
    const __m512 cx = _mm512_set1_ps(c[0]), cy = _mm512_set1_ps(c[1]), cz = _mm512_set1_ps(c[2]);
    const __m512 e2 = _mm512_set1_ps(eps2 > expansion_eps2_floor ? eps2 : expansion_eps2_floor);
    const __m512 three = _mm512_set1_ps(3.0f);
    const bool third = e.h > 0;
    const __m512 hv = _mm512_set1_ps(static_cast<float>(e.h));
    double acc3[24] = {e.p, e.s[0], e.s[1], e.s[2], e.s[3], e.s[4], e.s[5]};
    for (int k = 0; k < 15; ++k) acc3[7 + k] = e.u[k];
    for (uint32_t b0 = 0; b0 < s.n; b0 += source_block) {
        const uint32_t b1 = s.n - b0 < source_block ? s.n : b0 + source_block;
        __m512 f0, f1, f2, a, b00, b01, b02, b11, b12, b22, v0, v1, v2, t000, t001, t002, t011,
            t012, t022, t111, t112, t122, t222;
        f0 = f1 = f2 = a = b00 = b01 = b02 = b11 = b12 = b22 = v0 = v1 = v2 = t000 = t001 =
            t002 = t011 = t012 = t022 = t111 = t112 = t122 = t222 = _mm512_setzero_ps();
        alignas(64) float rx_[source_block], ry_[source_block], rz_[source_block],
            wg_[source_block], g2_[source_block], k_[source_block], mx_[source_block],
            my_[source_block], mz_[source_block];
        for (uint32_t j = b0; j < b1; j += 16) {
            const auto in =
                static_cast<__mmask16>(b1 - j >= 16 ? 0xffffu : (1u << (b1 - j)) - 1);
            __m512 rx = _mm512_sub_ps(cx, _mm512_maskz_loadu_ps(in, s.x + j)),
                   ry = _mm512_sub_ps(cy, _mm512_maskz_loadu_ps(in, s.y + j)),
                   rz = _mm512_sub_ps(cz, _mm512_maskz_loadu_ps(in, s.z + j));
            if (Split) {
                rx = _mm512_sub_ps(rx, _mm512_maskz_loadu_ps(in, s.xl + j));
                ry = _mm512_sub_ps(ry, _mm512_maskz_loadu_ps(in, s.yl + j));
                rz = _mm512_sub_ps(rz, _mm512_maskz_loadu_ps(in, s.zl + j));
            }
            const __m512 r2 =
                _mm512_fmadd_ps(rz, rz, _mm512_fmadd_ps(ry, ry, _mm512_mul_ps(rx, rx)));
            // 2 / R, or 0 for skipped sources and lanes past the list, which
            // then add exact zeros.
            const __mmask16 keep = _mm512_mask_cmp_ps_mask(in, r2, e2, _CMP_GT_OQ);
            const __m512 r = _mm512_maskz_rsqrt14_ps(keep, r2);
            const __m512 g = _mm512_mul_ps(r, _mm512_fnmadd_ps(r2, _mm512_mul_ps(r, r), three));
            const uint32_t o = j - b0;
            _mm512_store_ps(rx_ + o, rx);
            _mm512_store_ps(ry_ + o, ry);
            _mm512_store_ps(rz_ + o, rz);
            _mm512_store_ps(wg_ + o,
                            Weighted ? _mm512_mul_ps(_mm512_maskz_loadu_ps(in, s.w + j), g) : g);
            _mm512_store_ps(g2_ + o, _mm512_mul_ps(g, g));
            if (third) {
                // k = w g^3 h = 8 w h / R^3, as (w g) (g (g h)): g h <= 2
                // keeps it in range; m' = g r0 = 2 n.
                const __m512 wg = _mm512_load_ps(wg_ + o);
                _mm512_store_ps(k_ + o, _mm512_mul_ps(wg, _mm512_mul_ps(g, _mm512_mul_ps(g, hv))));
                _mm512_store_ps(mx_ + o, _mm512_mul_ps(g, rx));
                _mm512_store_ps(my_ + o, _mm512_mul_ps(g, ry));
                _mm512_store_ps(mz_ + o, _mm512_mul_ps(g, rz));
            }
        }
        for (uint32_t o = 0; o < b1 - b0; o += 16) {
            const __m512 rx = _mm512_load_ps(rx_ + o), ry = _mm512_load_ps(ry_ + o),
                         rz = _mm512_load_ps(rz_ + o), wg = _mm512_load_ps(wg_ + o),
                         g2 = _mm512_load_ps(g2_ + o);
            a = _mm512_add_ps(a, wg);
            const __m512 wx = _mm512_mul_ps(wg, rx), wy = _mm512_mul_ps(wg, ry),
                         wz = _mm512_mul_ps(wg, rz);
            f0 = _mm512_add_ps(f0, wx);
            f1 = _mm512_add_ps(f1, wy);
            f2 = _mm512_add_ps(f2, wz);
            const __m512 mx = _mm512_mul_ps(g2, rx), my = _mm512_mul_ps(g2, ry),
                         mz = _mm512_mul_ps(g2, rz);
            v0 = _mm512_fmadd_ps(wg, mx, v0);
            v1 = _mm512_fmadd_ps(wg, my, v1);
            v2 = _mm512_fmadd_ps(wg, mz, v2);
            __m512 p = _mm512_mul_ps(wx, mx);
            b00 = _mm512_add_ps(b00, p);
            t000 = _mm512_fmadd_ps(mx, p, t000);
            p = _mm512_mul_ps(wx, my);
            b01 = _mm512_add_ps(b01, p);
            t001 = _mm512_fmadd_ps(mx, p, t001);
            p = _mm512_mul_ps(wx, mz);
            b02 = _mm512_add_ps(b02, p);
            t002 = _mm512_fmadd_ps(mx, p, t002);
            p = _mm512_mul_ps(wy, my);
            b11 = _mm512_add_ps(b11, p);
            t011 = _mm512_fmadd_ps(mx, p, t011);
            t111 = _mm512_fmadd_ps(my, p, t111);
            p = _mm512_mul_ps(wy, mz);
            b12 = _mm512_add_ps(b12, p);
            t012 = _mm512_fmadd_ps(mx, p, t012);
            t112 = _mm512_fmadd_ps(my, p, t112);
            p = _mm512_mul_ps(wz, mz);
            b22 = _mm512_add_ps(b22, p);
            t022 = _mm512_fmadd_ps(mx, p, t022);
            t122 = _mm512_fmadd_ps(my, p, t122);
            t222 = _mm512_fmadd_ps(mz, p, t222);
        }
        const __m512 zero = _mm512_setzero_ps();
        _mm512_storeu_pd(acc, _mm512_fmadd_pd(sums8(f0, f1, f2, a, b00, b01, b02, b11), scale0,
                                              _mm512_loadu_pd(acc)));
        _mm512_storeu_pd(acc + 8,
                         _mm512_fmadd_pd(sums8(b12, b22, v0, v1, v2, t000, t001, t002), scale1,
                                         _mm512_loadu_pd(acc + 8)));
        _mm512_storeu_pd(acc + 16,
                         _mm512_fmadd_pd(sums8(t011, t012, t022, t111, t112, t122, t222, zero),
                                         scale2, _mm512_loadu_pd(acc + 16)));
        if (third) third_sums(k_, mx_, my_, mz_, b1 - b0, acc3);
    }
    if (third) {
        e.p = acc3[0];
        for (int k = 0; k < 6; ++k) e.s[k] = acc3[1 + k];
        for (int k = 0; k < 15; ++k) e.u[k] = acc3[7 + k];
    }
    double *const to[23] = {&e.f[0], &e.f[1], &e.f[2], &e.a,    &e.b[0], &e.b[1],
                            &e.b[2], &e.b[3], &e.b[4], &e.b[5], &e.v[0], &e.v[1],
                            &e.v[2], &e.t[0], &e.t[1], &e.t[2], &e.t[3], &e.t[4],
                            &e.t[5], &e.t[6], &e.t[7], &e.t[8], &e.t[9]};
    for (int k = 0; k < 23; ++k) *to[k] = acc[k];
}

}  // namespace

FLAME_AVX512 void expansion_add_avx512(const FloatPoints &s, const float c[3], float eps2,
                                       LocalExpansion &e) {
    if (s.w && s.xl)
        expansion_all<true, true>(s, c, eps2, e);
    else if (s.w)
        expansion_all<true, false>(s, c, eps2, e);
    else if (s.xl)
        expansion_all<false, true>(s, c, eps2, e);
    else
        expansion_all<false, false>(s, c, eps2, e);
}

FLAME_AVX512 void interaction_sum_avx512(const FloatPoints &t, const FloatPoints &s, float eps2,
                                         double *ox, double *oy, double *oz, Precision precision) {
    if (precision == Precision::fast)
        sum_any<true>(t, s, eps2, ox, oy, oz);
    else
        sum_any<false>(t, s, eps2, ox, oy, oz);
}

bool avx512_kernel_available() { return cpu_avx512f(); }

}  // namespace flame3d

#else

namespace flame3d {

// Never chosen: avx512_kernel_available() is false.
void interaction_sum_avx512(const FloatPoints &t, const FloatPoints &s, float eps2, double *ox,
                            double *oy, double *oz, Precision) {
    interaction_sum_portable(t, s, eps2, ox, oy, oz);
}

void expansion_add_avx512(const FloatPoints &s, const float c[3], float eps2, LocalExpansion &e) {
    expansion_add_portable(s, c, eps2, e);
}

bool avx512_kernel_available() { return false; }

}  // namespace flame3d

#endif
