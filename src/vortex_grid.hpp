// Only what matters near a particle: a vortex moves nothing beyond its outer
// radius, so the vortex term visits only the vortices whose sphere may contain
// the particle. A uniform grid over boxes that hold each vortex's sphere for a
// whole substep (VortexField::bounds_over) lists, for each cell, the vortices
// touching it in ascending order: the velocity is the brute-force sum with
// exact zeros left out, in the same order, so it is the same bit for bit, at
// t0 and at every newborn's birth time.
#pragma once
#include <cmath>
#include <cstdint>
#include <vector>

#include "buffer.hpp"
#include "scene.hpp"
#include "vec3.hpp"

namespace flame3d {

class VortexGrid {
public:
    static constexpr uint32_t max_cells = 32 * 32 * 32;

    // Reserve room for up to max_vortices. Allocates.
    void reserve(uint32_t max_vortices);
    // Index boxes[0..n): cells half as wide as the median box, a vortex listed
    // in every cell its box touches, the cells widened while the lists would
    // not fit the reserved room. Allocates nothing.
    void build(const Box *boxes, uint32_t n);
    // The indices of the vortices that may contain x, ascending; *count set.
    const uint32_t *query(Vec3 x, uint32_t *count) const {
        int64_t c[3];
        const double p[3] = {x.x, x.y, x.z};
        for (int a = 0; a < 3; ++a) {
            const double f = std::floor((p[a] - lo_[a]) * inv_h_);
            if (!(f >= 0.0 && f < static_cast<double>(dims_[a]))) { *count = 0; return nullptr; }
            c[a] = static_cast<int64_t>(f);
        }
        const int64_t cell = (c[2] * dims_[1] + c[1]) * dims_[0] + c[0];
        *count = start_[cell + 1] - start_[cell];
        return entries_.data() + start_[cell];
    }

private:
    double lo_[3] = {0, 0, 0}, inv_h_ = 1.0;
    int64_t dims_[3] = {0, 0, 0};
    // Reserved, written by each build before it reads them.
    Buffer<uint32_t> start_;    // cell c lists entries_[start_[c] .. start_[c + 1])
    Buffer<uint32_t> entries_;
    Buffer<double> scratch_;    // diameters, for the median
};

}  // namespace flame3d
