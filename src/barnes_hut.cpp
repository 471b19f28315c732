#include "barnes_hut.hpp"

#include <algorithm>
#include <cmath>

namespace flame3d {

void InteractionTree::reserve(uint32_t n) {
    cells_.resize(2 * static_cast<size_t>(n) + 1);
    order_.resize(n);
    scratch_.resize(n);
    octant_.resize(n);
}

void InteractionTree::build(const double *x, const double *y, const double *z, uint32_t n,
                            double eps) {
    x_ = x; y_ = y; z_ = z; n_ = n; eps_ = eps;
    used_ = 0;
    if (n == 0) return;
    for (uint32_t i = 0; i < n; ++i) order_[i] = i;
    used_ = 1;
    build_cell(0, 0, n, 0);
}

uint32_t InteractionTree::build_cell(uint32_t index, uint32_t begin, uint32_t end, int depth) {
    Cell cell;
    cell.begin = begin;
    cell.end = end;
    cell.children = 0;
    cell.first_child = 0;
    double sum[3] = {0, 0, 0};
    for (int a = 0; a < 3; ++a) { cell.lo[a] = INFINITY; cell.hi[a] = -INFINITY; }
    for (uint32_t j = begin; j < end; ++j) {
        const uint32_t i = order_[j];
        const double p[3] = {x_[i], y_[i], z_[i]};
        for (int a = 0; a < 3; ++a) {
            sum[a] += p[a];
            cell.lo[a] = std::min(cell.lo[a], p[a]);
            cell.hi[a] = std::max(cell.hi[a], p[a]);
        }
    }
    const double count = static_cast<double>(end - begin);
    cell.size = 0;
    for (int a = 0; a < 3; ++a) {
        cell.c[a] = sum[a] / count;
        cell.size = std::max(cell.size, cell.hi[a] - cell.lo[a]);
    }
    // A leaf: few points, or points that cannot be told apart; the depth
    // limit only guards the recursion (the tight bounds halve each level).
    if (end - begin <= leaf_size || cell.size <= eps_ || depth >= 200) {
        cells_[index] = cell;
        return index;
    }
    // Split at the centre of the bounds: the points at both ends of the
    // longest side fall on different sides, so there are at least two children.
    double mid[3];
    for (int a = 0; a < 3; ++a) mid[a] = 0.5 * (cell.lo[a] + cell.hi[a]);
    uint32_t counts[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (uint32_t j = begin; j < end; ++j) {
        const uint32_t i = order_[j];
        const uint8_t o = static_cast<uint8_t>((x_[i] >= mid[0]) | ((y_[i] >= mid[1]) << 1) |
                                               ((z_[i] >= mid[2]) << 2));
        octant_[j] = o;
        ++counts[o];
    }
    uint32_t start[8], at = begin;
    for (int o = 0; o < 8; ++o) { start[o] = at; at += counts[o]; }
    uint32_t fill[8];
    std::copy(start, start + 8, fill);
    for (uint32_t j = begin; j < end; ++j) scratch_[fill[octant_[j]]++] = order_[j];
    std::copy(scratch_.begin() + begin, scratch_.begin() + end, order_.begin() + begin);
    uint32_t children = 0;
    for (int o = 0; o < 8; ++o) children += counts[o] > 0;
    cell.first_child = used_;
    cell.children = children;
    used_ += children;
    cells_[index] = cell;
    uint32_t child = cell.first_child;
    for (int o = 0; o < 8; ++o)
        if (counts[o] > 0) build_cell(child++, start[o], start[o] + counts[o], depth + 1);
    return index;
}

uint64_t InteractionTree::add_forces(const double *x, const double *y, const double *z, double k,
                                     double theta, double eps, double *vx, double *vy,
                                     double *vz, uint64_t *pairs) const {
    if (n_ == 0) return 0;
    const double eps2 = eps * eps, theta2 = theta * theta;
    uint64_t visited = 0;
    // Depth-first, children in order: at most 7 pending siblings a level.
    uint32_t stack[8 * 202];
    uint64_t leaf_pairs = 0;
    for (uint32_t i = 0; i < n_; ++i) {
        const double p[3] = {x[i], y[i], z[i]};
        double s[3] = {0, 0, 0};
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Cell &c = cells_[stack[--top]];
            ++visited;
            if (c.children == 0) {
                leaf_pairs += c.end - c.begin;
                for (uint32_t j = c.begin; j < c.end; ++j) {
                    const uint32_t m = order_[j];
                    const double dx = p[0] - x[m], dy = p[1] - y[m], dz = p[2] - z[m];
                    const double d2 = dx * dx + dy * dy + dz * dz;
                    if (d2 <= eps2) continue;  // itself, and coincident pairs
                    const double inv = 1.0 / std::sqrt(d2);
                    s[0] += dx * inv; s[1] += dy * inv; s[2] += dz * inv;
                }
                continue;
            }
            const double dx = p[0] - c.c[0], dy = p[1] - c.c[1], dz = p[2] - c.c[2];
            const double d2 = dx * dx + dy * dy + dz * dz;
            const bool inside = p[0] >= c.lo[0] && p[0] <= c.hi[0] && p[1] >= c.lo[1] &&
                                p[1] <= c.hi[1] && p[2] >= c.lo[2] && p[2] <= c.hi[2];
            if (!inside && d2 > eps2 && c.size * c.size < theta2 * d2) {
                // The far cell as its particle count at its centroid.
                const double w = static_cast<double>(c.end - c.begin) / std::sqrt(d2);
                s[0] += dx * w; s[1] += dy * w; s[2] += dz * w;
                continue;
            }
            for (uint32_t ch = c.children; ch-- > 0;) stack[top++] = c.first_child + ch;
        }
        vx[i] += k * s[0];
        vy[i] += k * s[1];
        vz[i] += k * s[2];
    }
    *pairs += leaf_pairs;
    return visited;
}

}  // namespace flame3d
