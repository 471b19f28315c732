// Barnes-Hut for the interaction force (MODEL.md section 3): F_r is the
// gradient of sum |x - P_m|, whose far field is well approximated by a cell's
// particle count at its centroid. An octree over the particles; a cell of
// size s at distance d from the particle acts as a monopole when s < theta d
// and the particle is outside it. theta -> 0 opens every cell: the exact sum
// in another order.
#pragma once
#include <cstdint>
#include <vector>

namespace flame3d {

class InteractionTree {
public:
    static constexpr uint32_t leaf_size = 8;

    // Room for n particles: at most 2n - 1 cells (each inner cell is split
    // until its points part, so it has at least two children). Allocates.
    void reserve(uint32_t n);
    // Build over positions [0, n): deterministic for the same positions.
    // Points closer than eps are not told apart. Allocates nothing.
    void build(const double *x, const double *y, const double *z, uint32_t n, double eps);
    // Add k * (the tree's sum of unit vectors) to v for every particle;
    // returns the cells visited and adds the particle pairs of the leaves to
    // *pairs.
    uint64_t add_forces(const double *x, const double *y, const double *z, double k, double theta,
                        double eps, double *vx, double *vy, double *vz, uint64_t *pairs) const;

private:
    struct Cell {
        double c[3];            // centroid
        double lo[3], hi[3];    // bounds of its points
        double size;            // the largest side of the bounds
        uint32_t begin, end;    // its points: order_[begin .. end)
        uint32_t first_child;   // children are cells[first_child .. + children)
        uint32_t children;      // 0: a leaf
    };
    uint32_t build_cell(uint32_t index, uint32_t begin, uint32_t end, int depth);

    const double *x_ = nullptr, *y_ = nullptr, *z_ = nullptr;
    double eps_ = 0;
    uint32_t n_ = 0, used_ = 0;
    std::vector<Cell> cells_;
    std::vector<uint32_t> order_, scratch_;
    std::vector<uint8_t> octant_;
};

}  // namespace flame3d
