// The AVX-512 kernel: 16 targets a vector, up to four vectors sharing each
// broadcast source (register blocking), 1/|d| by rsqrt14 and one Newton step
// (relative error ~1e-7). The functions carry target attributes rather than
// the file a -mavx512f flag, so every build (TSan, fuzz, ASan) compiles the
// same code and the library still runs where AVX-512 is missing. Nothing
// from a header is instantiated here: an inline function emitted with
// AVX-512 code could be the copy the linker keeps for everyone.
#include "interaction_kernel.hpp"

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>

#define FLAME_AVX512 __attribute__((target("avx512f")))

namespace flame3d {
namespace {

// Adds -0.5 a (the sums carry a factor -2, see below) to o[0 .. 16), lanes
// of `mask` only.
FLAME_AVX512 inline void add_to_double(__m512 a, __mmask16 mask, double *o) {
    const __m512d half = _mm512_set1_pd(-0.5);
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
// the Newton step without its factor 0.5, which add_to_double applies.
template <int V, bool Weighted, bool Split>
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
                __m512 r = _mm512_maskz_rsqrt14_ps(keep, d2);
                const __m512 h = _mm512_fnmadd_ps(d2, _mm512_mul_ps(r, r), three);
                if (Weighted) r = _mm512_mul_ps(r, w);
                const __m512 g = _mm512_mul_ps(r, h);
                ax[v] = _mm512_fmadd_ps(dx, g, ax[v]);
                ay[v] = _mm512_fmadd_ps(dy, g, ay[v]);
                az[v] = _mm512_fmadd_ps(dz, g, az[v]);
            }
        }
        for (int v = 0; v < V; ++v) {
            const __mmask16 m = v == V - 1 ? last : static_cast<__mmask16>(0xffff);
            const uint32_t o = b + 16 * static_cast<uint32_t>(v);
            add_to_double(ax[v], m, ox + o);
            add_to_double(ay[v], m, oy + o);
            add_to_double(az[v], m, oz + o);
        }
    }
}

template <bool Weighted, bool Split>
FLAME_AVX512 void sum_all(const FloatPoints &t, const FloatPoints &s, float eps2, double *ox,
                          double *oy, double *oz) {
    uint32_t b = 0;
    for (; t.n - b >= 64; b += 64) tile<4, Weighted, Split>(t, b, 0xffff, s, eps2, ox, oy, oz);
    const uint32_t left = t.n - b;
    if (left == 0) return;
    const auto last = static_cast<__mmask16>(left % 16 == 0 ? 0xffffu : (1u << (left % 16)) - 1);
    switch ((left + 15) / 16) {
    case 1: tile<1, Weighted, Split>(t, b, last, s, eps2, ox, oy, oz); break;
    case 2: tile<2, Weighted, Split>(t, b, last, s, eps2, ox, oy, oz); break;
    case 3: tile<3, Weighted, Split>(t, b, last, s, eps2, ox, oy, oz); break;
    default: tile<4, Weighted, Split>(t, b, last, s, eps2, ox, oy, oz); break;
    }
}

}  // namespace

FLAME_AVX512 void interaction_sum_avx512(const FloatPoints &t, const FloatPoints &s, float eps2,
                                         double *ox, double *oy, double *oz) {
    if (s.w && s.xl)
        sum_all<true, true>(t, s, eps2, ox, oy, oz);
    else if (s.w)
        sum_all<true, false>(t, s, eps2, ox, oy, oz);
    else if (s.xl)
        sum_all<false, true>(t, s, eps2, ox, oy, oz);
    else
        sum_all<false, false>(t, s, eps2, ox, oy, oz);
}

// The CPU and the OS (which must save the zmm registers): libgcc and
// compiler-rt check both. The init makes it safe before static constructors.
bool avx512_kernel_available() {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f");
}

}  // namespace flame3d

#else

namespace flame3d {

// Never chosen: avx512_kernel_available() is false.
void interaction_sum_avx512(const FloatPoints &t, const FloatPoints &s, float eps2, double *ox,
                            double *oy, double *oz) {
    interaction_sum_portable(t, s, eps2, ox, oy, oz);
}

bool avx512_kernel_available() { return false; }

}  // namespace flame3d

#endif
