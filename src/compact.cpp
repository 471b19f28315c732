// The compaction's moves (ParticleStore::compact) eight particles at a time:
// the marks of eight give a byte of which are alive, a table the order in
// which a permute lays them side by side, and each of the six columns is
// loaded, permuted and stored whole, the lanes past the survivors landing on
// places that a later store overwrites or that lie outside the window. The
// same survivors in the same places as the portable loop (particles.hpp),
// which moves one particle at a time: their bits are moved, never computed
// on (test_compact_kernels).
#include <cstring>

#include "particles.hpp"

#include "cpu.hpp"
#if FLAME_X86
#include <immintrin.h>
#endif

namespace flame3d {

#if FLAME_X86
namespace {

// For each byte m of alive bits, the lanes of the survivors in order: from
// lane 0 on (down, the survivors move to lower places) or ending at lane 7
// (up), a lane index a byte.
struct SurvivorLanes {
    uint64_t up[256], down[256];
};
constexpr SurvivorLanes make_survivor_lanes() {
    SurvivorLanes t{};
    for (unsigned m = 0; m < 256; ++m) {
        unsigned n = 0;
        for (unsigned k = 0; k < 8; ++k) n += m >> k & 1;
        unsigned j = 0;
        for (unsigned k = 0; k < 8; ++k) {
            if (!(m >> k & 1)) continue;
            t.down[m] |= uint64_t{k} << (8 * j);
            t.up[m] |= uint64_t{k} << (8 * (8 - n + j));
            ++j;
        }
    }
    return t;
}
constexpr SurvivorLanes survivor_lanes = make_survivor_lanes();

// Which of the eight particles at alive + i live: the census' marks are 0
// or 1, a byte each.
__attribute__((target("bmi2"))) inline unsigned alive_bits(const uint8_t *alive, uint32_t i) {
    uint64_t a;
    std::memcpy(&a, alive + i, 8);
    return static_cast<unsigned>(_pext_u64(a, 0x0101010101010101ull));
}

__attribute__((target("avx512f"))) inline void move8(const CompactColumns &c, __m512i lanes, uint32_t from,
                                                     uint32_t to) {
    // (The maskz forms: the plain ones trip GCC 12's -Wmaybe-uninitialized.)
    if (c.x)
        for (double *p : {c.x, c.y, c.z})
            _mm512_storeu_pd(p + to, _mm512_maskz_permutexvar_pd(0xff, lanes, _mm512_loadu_pd(p + from)));
    if (c.birth) {
        for (double *p : {c.birth, c.lifetime})
            _mm512_storeu_pd(p + to, _mm512_maskz_permutexvar_pd(0xff, lanes, _mm512_loadu_pd(p + from)));
        _mm512_storeu_si512(c.id + to, _mm512_maskz_permutexvar_epi64(0xff, lanes, _mm512_loadu_si512(c.id + from)));
    }
}

}  // namespace

// From the top down: each group's survivors stored so that the last ends at
// w. w >= i + 7 at a group [i, i + 8) (w is i + 7 plus the dead above it),
// so the store overwrites only the group itself or places above it whose
// particles have moved already.
__attribute__((target("avx512f,bmi2"))) uint32_t compact_up_avx512(const CompactColumns &c,
                                                                   const uint8_t *alive, uint32_t lo,
                                                                   uint32_t hi, uint32_t w) {
    while (hi - lo >= 8) {
        const uint32_t i = hi - 8;
        const unsigned m = alive_bits(alive, i);
        move8(c, _mm512_maskz_cvtepu8_epi64(0xff, _mm_cvtsi64_si128(static_cast<long long>(survivor_lanes.up[m]))), i,
              w - 7);
        w -= static_cast<uint32_t>(__builtin_popcount(m));
        hi = i;
    }
    return compact_up_portable(c, alive, lo, hi, w);
}

// From the bottom up: each group's survivors stored from w on. w < i at a
// group [i, i + 8) (a dead one at least lies below it), so the store
// overwrites only the group itself or places below it that are the next
// survivors' places.
__attribute__((target("avx512f,bmi2"))) uint32_t compact_down_avx512(const CompactColumns &c,
                                                                     const uint8_t *alive, uint32_t lo,
                                                                     uint32_t hi, uint32_t w) {
    uint32_t i = lo;
    for (; hi - i >= 8; i += 8) {
        const unsigned m = alive_bits(alive, i);
        move8(c, _mm512_maskz_cvtepu8_epi64(0xff, _mm_cvtsi64_si128(static_cast<long long>(survivor_lanes.down[m]))), i, w);
        w += static_cast<uint32_t>(__builtin_popcount(m));
    }
    return compact_down_portable(c, alive, i, hi, w);
}

bool compact_avx512_available() {
    static const bool yes = [] {
        __builtin_cpu_init();
        return cpu_avx512f() && __builtin_cpu_supports("bmi2");
    }();
    return yes;
}
#else
uint32_t compact_up_avx512(const CompactColumns &c, const uint8_t *alive, uint32_t lo, uint32_t hi, uint32_t w) {
    return compact_up_portable(c, alive, lo, hi, w);
}
uint32_t compact_down_avx512(const CompactColumns &c, const uint8_t *alive, uint32_t lo, uint32_t hi,
                             uint32_t w) {
    return compact_down_portable(c, alive, lo, hi, w);
}
bool compact_avx512_available() { return false; }
#endif

}  // namespace flame3d
