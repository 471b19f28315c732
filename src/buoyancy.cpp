// The buoyancy of particles that share one stage time (buoyancy.hpp): the
// scalar loop, and eight at a time in AVX-512, which does what temperature()
// and model_exp() do operation by operation (built with -ffp-contract=off, so
// that neither is fused into fma): the same bits. A block of eight with an
// exponent outside model_exp's range takes the scalar loop (never in a flame:
// the exponent u - 1 is in [-1, 0]). The exp of the C library took most of the
// buoyancy's 5.8 ns a particle.
#include "buoyancy.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "cpu.hpp"
#if FLAME_X86
#include <immintrin.h>
#endif

namespace flame3d {

namespace {

// model_exp's numbers, for both of its loops: its range, the reduction's
// constants and the Taylor coefficients 1/n!, n = 13 down to 0 (Horner's
// order).
constexpr double exp_lo = -708.0, exp_hi = 709.0;
constexpr double log2e = 1.4426950408889634074, ln2_hi = 6.93147180369123816490e-01,
                 ln2_lo = 1.90821492927058770002e-10;
constexpr double taylor[14] = {1.0 / 6227020800.0, 1.0 / 479001600.0, 1.0 / 39916800.0,
                               1.0 / 3628800.0,    1.0 / 362880.0,    1.0 / 40320.0,
                               1.0 / 5040.0,       1.0 / 720.0,       1.0 / 120.0,
                               1.0 / 24.0,         1.0 / 6.0,         0.5,
                               1.0,                1.0};

}  // namespace

double model_exp(double x) {
    if (!(x >= exp_lo && x <= exp_hi)) return std::exp(x);
    const double k = std::nearbyint(x * log2e);
    const double r = (x - k * ln2_hi) - k * ln2_lo;
    double p = taylor[0];
    for (int n = 1; n < 14; ++n) p = p * r + taylor[n];
    const uint64_t bits = static_cast<uint64_t>(static_cast<int64_t>(k) + 1023) << 52;
    double scale;
    std::memcpy(&scale, &bits, sizeof scale);
    return p * scale;
}

double temperature(int curve, double e_max, double age, double T) {
    const double u = std::min(age / T, 1.0);
    const double e = e_max * model_exp(u - 1.0);
    if (curve == temperature_fade) {
        const double u2 = u * u;
        return e * (1.0 - u2 * u2);
    }
    return e;
}

namespace {

// The time of particle i: t, or for newborns birth + c (t1 - birth), as
// Stage::newborn_time (test_vector_buoyancy compares with it).
struct Times {
    bool own;
    double t, c, t1;
    double at(double birth) const { return own ? birth + c * (t1 - birth) : t; }
};

void add_scalar(int curve, double e_max, double k_a, const Times &tm, const double *birth,
                const double *lifetime, double *vy, uint32_t b, uint32_t e) {
    for (uint32_t i = b; i < e; ++i)
        vy[i] += buoyancy_velocity(k_a, temperature(curve, e_max, tm.at(birth[i]) - birth[i], lifetime[i]));
}

#if FLAME_X86
__attribute__((target("avx512f"))) uint32_t add_avx512(int curve, double e_max, double k_a,
                                                       const Times &tm, const double *birth,
                                                       const double *lifetime, double *vy,
                                                       uint32_t b, uint32_t e) {
    const __m512d tv = _mm512_set1_pd(tm.t), cv = _mm512_set1_pd(tm.c), t1v = _mm512_set1_pd(tm.t1);
    const __m512d one = _mm512_set1_pd(1.0);
    const __m512d emax = _mm512_set1_pd(e_max), ka = _mm512_set1_pd(k_a);
    const __m512d lo = _mm512_set1_pd(exp_lo), hi = _mm512_set1_pd(exp_hi);
    const __m512d log2ev = _mm512_set1_pd(log2e), ln2_hiv = _mm512_set1_pd(ln2_hi);
    const __m512d ln2_lov = _mm512_set1_pd(ln2_lo);
    const bool fade = curve == temperature_fade;
    uint32_t i = b;
    for (; i + 8 <= e; i += 8) {
        const __m512d bi = _mm512_loadu_pd(birth + i);
        const __m512d ti = tm.own ? _mm512_add_pd(bi, _mm512_mul_pd(cv, _mm512_sub_pd(t1v, bi))) : tv;
        const __m512d age = _mm512_sub_pd(ti, bi);
        // std::min(age / T, 1.0): (1 < a) ? 1 : a, which min_pd(1, a) is (a NaN too).
        const __m512d u = _mm512_maskz_min_pd(0xff, one, _mm512_div_pd(age, _mm512_loadu_pd(lifetime + i)));
        const __m512d x = _mm512_sub_pd(u, one);
        const __mmask8 in = _mm512_cmp_pd_mask(x, lo, _CMP_GE_OQ) & _mm512_cmp_pd_mask(x, hi, _CMP_LE_OQ);
        if (in != 0xff) {
            add_scalar(curve, e_max, k_a, tm, birth, lifetime, vy, i, i + 8);
            continue;
        }
        const __m512d k = _mm512_maskz_roundscale_pd(0xff, _mm512_mul_pd(x, log2ev),
                                                     _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
        const __m512d r = _mm512_sub_pd(_mm512_sub_pd(x, _mm512_mul_pd(k, ln2_hiv)), _mm512_mul_pd(k, ln2_lov));
        __m512d p = _mm512_set1_pd(taylor[0]);
        for (int n = 1; n < 14; ++n) p = _mm512_add_pd(_mm512_mul_pd(p, r), _mm512_set1_pd(taylor[n]));
        // 2^k from k's integer (|k| <= 1022 here): (k + 1023) << 52.
        // (The maskz forms: the plain ones trip GCC 12's -Wmaybe-uninitialized.)
        const __m512i ki = _mm512_maskz_cvtepi32_epi64(0xff, _mm512_maskz_cvtpd_epi32(0xff, k));
        const __m512i bits = _mm512_maskz_slli_epi64(0xff, _mm512_add_epi64(ki, _mm512_set1_epi64(1023)), 52);
        __m512d temp = _mm512_mul_pd(emax, _mm512_mul_pd(p, _mm512_castsi512_pd(bits)));
        if (fade) {
            const __m512d u2 = _mm512_mul_pd(u, u);
            temp = _mm512_mul_pd(temp, _mm512_sub_pd(one, _mm512_mul_pd(u2, u2)));
        }
        _mm512_storeu_pd(vy + i, _mm512_add_pd(_mm512_loadu_pd(vy + i), _mm512_mul_pd(ka, temp)));
    }
    return i;
}
#endif

}  // namespace

bool vector_buoyancy() { return cpu_avx512f(); }

namespace {
void add_any(int curve, double e_max, double k_a, const Times &tm, const double *birth,
             const double *lifetime, double *vy, uint32_t b, uint32_t e) {
#if FLAME_X86
    if (cpu_avx512f()) b = add_avx512(curve, e_max, k_a, tm, birth, lifetime, vy, b, e);
#endif
    add_scalar(curve, e_max, k_a, tm, birth, lifetime, vy, b, e);
}
}  // namespace

void add_buoyancy(int curve, double e_max, double k_a, double t, const double *birth,
                  const double *lifetime, double *vy, uint32_t b, uint32_t e) {
    add_any(curve, e_max, k_a, {false, t, 0.0, 0.0}, birth, lifetime, vy, b, e);
}

void add_newborn_buoyancy(int curve, double e_max, double k_a, double c, double t1,
                          const double *birth, const double *lifetime, double *vy, uint32_t b,
                          uint32_t e) {
    add_any(curve, e_max, k_a, {true, 0.0, c, t1}, birth, lifetime, vy, b, e);
}

}  // namespace flame3d
