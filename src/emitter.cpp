#include "emitter.hpp"

#include <cmath>

#include "random.hpp"

#include "cpu.hpp"
#if FLAME_X86
#include <immintrin.h>
#endif

namespace flame3d {

void Emitter::reset(double t0, double rate) {
    next_ = 0;
    set_rate(t0, rate);
}

void Emitter::set_rate(double t, double rate) {
    epoch_index_ = next_;
    epoch_time_ = t;
    rate_ = rate;
}

uint64_t Emitter::count_before(double t) const {
    if (!(rate_ > 0.0) || t <= epoch_time_) return 0;
    // Estimate from the closed form, then settle it against birth_time itself
    // so that the count agrees bit for bit with the times births get.
    const double span = (t - epoch_time_) * rate_;
    if (span >= 0x1p62) return UINT64_MAX / 4;  // far beyond any capacity
    uint64_t end = epoch_index_ + static_cast<uint64_t>(std::ceil(span));
    while (end > next_ && birth_time(end - 1) >= t) --end;
    while (birth_time(end) < t) ++end;
    return end > next_ ? end - next_ : 0;
}

EmitterSpec Emitter::spec(const Scene &scene, uint32_t e) {
    EmitterSpec s = scene.emitters[e];
    if (e == 0) {
        const Params &p = scene.params;
        s.size = p[FLAME_PARAM_EMIT_SIZE];
        s.rate = p[FLAME_PARAM_EMIT_RATE];
        s.grid = p[FLAME_PARAM_EMIT_GRID];
        s.jitter = p[FLAME_PARAM_EMIT_JITTER];
    }
    return s;
}

namespace {

// Offset of cell i of n, jittered by u in [0, 1), on a segment of length size
// centred on 0.
double cell(double i, double n, double jitter, double u, double size) {
    return ((i + 0.5 + jitter * (u - 0.5)) / n - 0.5) * size;
}

}  // namespace

Emitter::Birth Emitter::birth(const Scene &scene, const EmitterSpec &spec, uint64_t seed,
                              uint64_t id, uint64_t k) {
    const Params &p = scene.params;
    const Draws d = draw(seed, DrawKind::particle, id, 0);
    const uint64_t n = static_cast<uint64_t>(spec.grid);
    const double nd = static_cast<double>(n), size = spec.size;
    Vec3 off;
    switch (spec.shape) {
    case EmitterShape::grid: {
        const uint64_t g = k % (n * n);
        off = {cell(static_cast<double>(g % n), nd, spec.jitter, d.u[0], size), 0.0,
               cell(static_cast<double>(g / n), nd, spec.jitter, d.u[1], size)};
        break;
    }
    case EmitterShape::point:
        break;
    case EmitterShape::disk: {
        // Uniform in area: the radius goes as the square root.
        const double r = 0.5 * size * std::sqrt(d.u[0]), a = 2.0 * M_PI * d.u[1];
        off = {r * std::cos(a), 0.0, r * std::sin(a)};
        break;
    }
    case EmitterShape::line:
        off = {cell(static_cast<double>(k % n), nd, spec.jitter, d.u[0], size), 0.0, 0.0};
        break;
    case EmitterShape::box:
        off = {(d.u[0] - 0.5) * size, (d.u[1] - 0.5) * size, (d.u[3] - 0.5) * size};
        break;
    }
    Birth b;
    b.position = spec.centre + off;
    b.lifetime = p[FLAME_PARAM_PARTICLE_LIFETIME] *
                 (1.0 + p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] * (d.u[2] - 0.5));
    return b;
}

namespace {

#if FLAME_X86
// The full 64-bit products of the lanes' low words, and the lanes' high
// words: the maskz forms (the plain ones trip GCC 12's -Wmaybe-uninitialized).
FLAME_AVX512_INLINE __m512i mul_low_words(__m512i a, __m512i b) { return _mm512_maskz_mul_epu32(0xff, a, b); }
FLAME_AVX512_INLINE __m512i high_words(__m512i a) { return _mm512_maskz_srli_epi64(0xff, a, 32); }
// u = (r + 0.5) 2^-32 of the 32-bit words in w's lanes (draw()).
FLAME_AVX512_INLINE __m512d unit_avx512(__m512i w) {
    return _mm512_mul_pd(_mm512_add_pd(_mm512_maskz_cvtepu32_pd(0xff, _mm512_maskz_cvtepi64_epi32(0xff, w)),
                                       _mm512_set1_pd(0.5)),
                         _mm512_set1_pd(0x1p-32));
}
// cell(i, n, jitter, u, size) = ((i + 0.5 + jitter (u - 0.5)) / n - 0.5) size
FLAME_AVX512_INLINE __m512d cell_avx512(__m512d i, __m512d n, __m512d jitter, __m512d u, __m512d size) {
    const __m512d half = _mm512_set1_pd(0.5);
    const __m512d a = _mm512_add_pd(_mm512_add_pd(i, half), _mm512_mul_pd(jitter, _mm512_sub_pd(u, half)));
    return _mm512_mul_pd(_mm512_sub_pd(_mm512_div_pd(a, n), half), size);
}

// Eight births of a grid emitter a loop: Philox4x32-10 on eight counters,
// each 32-bit word in a 64-bit lane (the multiplies take the low 32 bits of
// each and give all 64 of the product), then cell() and the lifetime in
// doubles, operation by operation as birth() does them (this file is built
// with -ffp-contract=off: nothing fused into fma, in either path). The
// cells' indices are counted on from k0's (no division); the birth times
// are the integer k - epoch_index converted once and added to exactly
// (below 2^53, checked by the caller). Returns how many it did: n rounded
// down to a multiple of eight.
__attribute__((target("avx512f"))) uint32_t grid_births_avx512(
    const Scene &scene, const EmitterSpec &spec, uint64_t seed, uint32_t e, uint64_t k0,
    uint32_t n, double epoch_time, double first_offset, double rate, const Emitter::Births &out) {
    const Params &p = scene.params;
    const auto g = static_cast<uint64_t>(spec.grid);
    const double nd = static_cast<double>(g), size = spec.size, jitter = spec.jitter;
    const double L = p[FLAME_PARAM_PARTICLE_LIFETIME], J = p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER];
    uint32_t keys[10][2];
    keys[0][0] = static_cast<uint32_t>(seed);
    keys[0][1] = static_cast<uint32_t>(seed >> 32);
    for (int r = 1; r < 10; ++r) {
        keys[r][0] = keys[r - 1][0] + PHILOX_W32_0;
        keys[r][1] = keys[r - 1][1] + PHILOX_W32_1;
    }
    const __m512i low32 = _mm512_set1_epi64(0xffffffffLL);
    const __m512i m0 = _mm512_set1_epi64(PHILOX_M4x32_0), m1 = _mm512_set1_epi64(PHILOX_M4x32_1);
    const __m512i lane = _mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0);
    const __m512d half = _mm512_set1_pd(0.5), one = _mm512_set1_pd(1.0);
    const __m512d ndv = _mm512_set1_pd(nd), sizev = _mm512_set1_pd(size), jitterv = _mm512_set1_pd(jitter);
    const __m512d Lv = _mm512_set1_pd(L), Jv = _mm512_set1_pd(J), ratev = _mm512_set1_pd(rate);
    const __m512d cx = _mm512_set1_pd(spec.centre.x), cz = _mm512_set1_pd(spec.centre.z);
    const __m512d y = _mm512_set1_pd(spec.centre.y + 0.0), epoch = _mm512_set1_pd(epoch_time);
    // The cell of particle k0: k0 mod N^2, as column and row.
    const uint64_t c0 = k0 % (g * g);
    uint64_t ix = c0 % g, iz = c0 / g;
    const uint64_t id0 = Emitter::particle_id(e, k0);
    uint32_t j = 0;
    for (; j + 8 <= n; j += 8) {
        alignas(64) double cxs[8], czs[8];
        for (int l = 0; l < 8; ++l) {
            cxs[l] = static_cast<double>(ix);
            czs[l] = static_cast<double>(iz);
            if (++ix == g) {
                ix = 0;
                if (++iz == g) iz = 0;
            }
        }
        // Counter {kind, id low, id high, block 0}, key {seed low, seed high}.
        const __m512i id = _mm512_add_epi64(_mm512_set1_epi64(static_cast<long long>(id0 + j)), lane);
        __m512i w0 = _mm512_set1_epi64(static_cast<long long>(DrawKind::particle));
        __m512i w1 = _mm512_and_si512(id, low32);
        __m512i w2 = high_words(id);
        __m512i w3 = _mm512_setzero_si512();
        for (int r = 0; r < 10; ++r) {
            const __m512i p0 = mul_low_words(m0, w0), p1 = mul_low_words(m1, w2);
            const __m512i k0v = _mm512_set1_epi64(keys[r][0]), k1v = _mm512_set1_epi64(keys[r][1]);
            w0 = _mm512_xor_si512(_mm512_xor_si512(high_words(p1), w1), k0v);
            w1 = _mm512_and_si512(p1, low32);
            w2 = _mm512_xor_si512(_mm512_xor_si512(high_words(p0), w3), k1v);
            w3 = _mm512_and_si512(p0, low32);
        }
        const __m512d u0 = unit_avx512(w0), u1 = unit_avx512(w1), u2 = unit_avx512(w2);
        const __m512d ox = cell_avx512(_mm512_load_pd(cxs), ndv, jitterv, u0, sizev);
        const __m512d oz = cell_avx512(_mm512_load_pd(czs), ndv, jitterv, u1, sizev);
        _mm512_storeu_pd(out.x + j, _mm512_add_pd(cx, ox));
        _mm512_storeu_pd(out.y + j, y);
        _mm512_storeu_pd(out.z + j, _mm512_add_pd(cz, oz));
        _mm512_storeu_pd(out.lifetime + j,
                         _mm512_mul_pd(Lv, _mm512_add_pd(one, _mm512_mul_pd(Jv, _mm512_sub_pd(u2, half)))));
        const __m512d kd = _mm512_add_pd(_mm512_set1_pd(first_offset + j),
                                         _mm512_set_pd(7, 6, 5, 4, 3, 2, 1, 0));
        _mm512_storeu_pd(out.birth + j, _mm512_add_pd(epoch, _mm512_div_pd(kd, ratev)));
        _mm512_storeu_si512(out.id + j, id);
    }
    return j;
}
#endif

}  // namespace

bool Emitter::vector_births() { return cpu_avx512f(); }

void Emitter::births(const Scene &scene, const EmitterSpec &spec, uint64_t seed, uint32_t e,
                     uint64_t k0, uint32_t n, const Births &out) const {
    uint32_t j = 0;
#if FLAME_X86
    // k - epoch_index exact in a double, and k within the id's 48 bits (the
    // ids are then k0's plus j).
    if (spec.shape == EmitterShape::grid && n >= 8 && cpu_avx512f() && k0 >= epoch_index_ &&
        k0 - epoch_index_ < (uint64_t{1} << 53) - n && k0 < (uint64_t{1} << 48) - n)
        j = grid_births_avx512(scene, spec, seed, e, k0, n, epoch_time_,
                               static_cast<double>(k0 - epoch_index_), rate_, out);
#endif
    for (; j < n; ++j) {
        const uint64_t k = k0 + j, id = particle_id(e, k);
        const Birth b = birth(scene, spec, seed, id, k);
        out.x[j] = b.position.x;
        out.y[j] = b.position.y;
        out.z[j] = b.position.z;
        out.birth[j] = birth_time(k);
        out.lifetime[j] = b.lifetime;
        out.id[j] = id;
    }
}

}  // namespace flame3d
