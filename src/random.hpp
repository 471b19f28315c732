// Identity-keyed random draws (MODEL.md section 1).
//
// Every draw is a pure function of (seed, kind, index, slot): the draws of
// particle k, or of the r-th rebirth of vortex slot j, do not depend on how
// many substeps ran before, on the integrator or on thread count. Philox4x32-10
// (Random123, Salmon et al. 2011) is the counter-based generator.
#pragma once
#include <Random123/philox.h>
#include <cstdint>

namespace flame3d {

enum class DrawKind : uint32_t {
    particle = 1,  // index = particle number k
    vortex = 2,    // index = (slot j << 32) | rebirth r
};

// Four uniform doubles in the open interval (0, 1) for one (kind, index, block).
struct Draws {
    double u[4];
};

inline Draws draw(uint64_t seed, DrawKind kind, uint64_t index, uint32_t block) {
    using G = r123::Philox4x32;
    G gen;
    G::ctr_type ctr = {{static_cast<uint32_t>(kind), static_cast<uint32_t>(index),
                        static_cast<uint32_t>(index >> 32), block}};
    G::key_type key = {{static_cast<uint32_t>(seed), static_cast<uint32_t>(seed >> 32)}};
    G::ctr_type r = gen(ctr, key);
    Draws d;
    for (int i = 0; i < 4; ++i) d.u[i] = (static_cast<double>(r.v[i]) + 0.5) * 0x1p-32;
    return d;
}

// A uniform value in [lo, hi] from a unit draw u.
inline double lerp(double lo, double hi, double u) { return lo + (hi - lo) * u; }

}  // namespace flame3d
