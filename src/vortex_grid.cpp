#include "vortex_grid.hpp"

#include <algorithm>
#include <cmath>

namespace flame3d {

void VortexGrid::reserve(uint32_t max_vortices) {
    start_.resize(max_cells + 1);
    // Room for 8 cells a vortex and a few cells' worth of the large ones.
    entries_.resize(static_cast<size_t>(max_vortices) * 8 + 4 * size_t{max_cells});
    scratch_.resize(max_vortices);
}

namespace {

// A box a little larger, so that rounding in the cell arithmetic never leaves
// out a vortex whose sphere holds the point.
Box widened(const Box &b) {
    const double m = 1e-9 * std::max({b.hi.x - b.lo.x, b.hi.y - b.lo.y, b.hi.z - b.lo.z}) + 1e-300;
    return {{b.lo.x - m, b.lo.y - m, b.lo.z - m}, {b.hi.x + m, b.hi.y + m, b.hi.z + m}};
}

double axis(const Vec3 &v, int a) { return a == 0 ? v.x : a == 1 ? v.y : v.z; }

}  // namespace

void VortexGrid::build(const Box *boxes, uint32_t n) {
    dims_[0] = dims_[1] = dims_[2] = 0;
    if (n == 0) return;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t i = 0; i < n; ++i) {
        const Box b = widened(boxes[i]);
        double side = 0.0;
        for (int a = 0; a < 3; ++a) {
            lo[a] = std::min(lo[a], axis(b.lo, a));
            hi[a] = std::max(hi[a], axis(b.hi, a));
            side = std::max(side, axis(b.hi, a) - axis(b.lo, a));
        }
        scratch_[i] = side;
    }
    std::nth_element(scratch_.begin(), scratch_.begin() + n / 2, scratch_.begin() + n);
    // Half the median box: a cell lists the vortices within (cell + box) of
    // it, so smaller cells mean fewer needless visits.
    double h = std::max(0.5 * scratch_[n / 2], 1e-300);
    // The cells a box touches along an axis, for cell width 1/inv.
    auto span = [](double l, double u, double lo_a, double inv) {
        return static_cast<int64_t>(std::floor((u - lo_a) * inv)) -
               static_cast<int64_t>(std::floor((l - lo_a) * inv)) + 1;
    };
    for (;;) {
        const double inv = 1.0 / h;
        double cells = 1.0;
        for (int a = 0; a < 3; ++a) cells *= std::max(1.0, std::ceil((hi[a] - lo[a]) * inv));
        double entries = 0.0;
        if (cells <= max_cells)
            for (uint32_t i = 0; i < n && entries <= static_cast<double>(entries_.size()); ++i) {
                const Box b = widened(boxes[i]);
                double e = 1.0;
                for (int a = 0; a < 3; ++a)
                    e *= static_cast<double>(span(axis(b.lo, a), axis(b.hi, a), lo[a], inv));
                entries += e;
            }
        if (cells <= max_cells && entries <= static_cast<double>(entries_.size())) break;
        h *= 1.25;
    }
    inv_h_ = 1.0 / h;
    for (int a = 0; a < 3; ++a) {
        lo_[a] = lo[a];
        dims_[a] = std::max<int64_t>(1, static_cast<int64_t>(std::ceil((hi[a] - lo[a]) * inv_h_)));
    }
    const int64_t ncell = dims_[0] * dims_[1] * dims_[2];
    // Counting sort: cell sizes, offsets, then the vortices in ascending order.
    auto cell_range = [&](const Box &box, int64_t r0[3], int64_t r1[3]) {
        const Box b = widened(box);
        for (int a = 0; a < 3; ++a) {
            r0[a] = std::clamp<int64_t>(static_cast<int64_t>(std::floor((axis(b.lo, a) - lo_[a]) * inv_h_)), 0, dims_[a] - 1);
            r1[a] = std::clamp<int64_t>(static_cast<int64_t>(std::floor((axis(b.hi, a) - lo_[a]) * inv_h_)), 0, dims_[a] - 1);
        }
    };
    std::fill_n(start_.begin(), ncell + 1, 0u);
    for (int pass = 0; pass < 2; ++pass) {
        for (uint32_t i = 0; i < n; ++i) {
            int64_t r0[3], r1[3];
            cell_range(boxes[i], r0, r1);
            for (int64_t z = r0[2]; z <= r1[2]; ++z)
                for (int64_t y = r0[1]; y <= r1[1]; ++y)
                    for (int64_t x = r0[0]; x <= r1[0]; ++x) {
                        const int64_t cell = (z * dims_[1] + y) * dims_[0] + x;
                        if (pass == 0) ++start_[cell + 1];
                        else entries_[start_[cell]++] = i;
                    }
        }
        if (pass == 0) {
            for (int64_t c = 0; c < ncell; ++c) start_[c + 1] += start_[c];
        } else {
            // The fill advanced each start to the next cell's: shift back.
            for (int64_t c = ncell; c > 0; --c) start_[c] = start_[c - 1];
            start_[0] = 0;
        }
    }
}

}  // namespace flame3d
