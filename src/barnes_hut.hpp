// Barnes-Hut for the interaction force (MODEL.md section 3): F_r is the
// gradient of sum |x - P_m|, whose far field is well approximated by a cell's
// particle count at its centroid. An octree over the particles; a cell of
// size s acts as a monopole on a group of targets when s < theta d for d the
// distance from its centroid to the group's bounds, and the bounds are apart
// from the cell's: the per-particle rule for the group's nearest point, so
// no target gets a looser approximation than it would alone. theta -> 0
// opens every cell: the exact sum in another order.
//
// The targets of a group (a cell of at most group_size particles) share one
// walk: its far cells (weighted) and the particles of its near leaves (unit
// weight) are listed, then summed by the float kernel (interaction_kernel.hpp);
// far cells far from the whole group too go into the group's local expansion
// instead (max_expansion_ratio below).
// The walk tests the children of two cells together (at most 8 each), in one
// AVX-512 vector where the kernel is AVX-512's (no branch a child to
// mispredict), and lists the same cells in the same order either way. Groups
// run in parallel; each group's result depends on the positions alone.
#pragma once
#include <cstdint>
#include <vector>

#include "buffer.hpp"
#include "interaction.hpp"
#include "interaction_kernel.hpp"
#include "tasks.hpp"

namespace flame3d {

class InteractionTree {
public:
    // Measured at 1e6 particles, theta 0.5: groups of 256 walk a third as
    // often as groups of 64 and fill the 16-lane vectors, for ~1.5x the
    // pairs a target sums; 0.9 s against 1.5 s on one core. With the
    // third-order expansions, 512 against 256 (a driver calling the tree,
    // two threads, medians of 4-5 interleaved runs): forces at 10^6 309-314
    // against 309-328 ms, 10^4 and 10^5 alike; RMS error at 10^4 0.00312
    // against 0.00354, 10^5 0.00475 against 0.00491, 10^6 0.00688 against
    // 0.00706. 1024: 380 ms.
    static constexpr uint32_t leaf_size = 16;    // most points in a leaf
    static constexpr uint32_t group_size = 512;  // most targets sharing a walk
    // Sources a list holds before it is summed and emptied: where that
    // happens depends on the walk alone, so results do not change with it.
    static constexpr uint32_t list_size = 4096;
    // Near leaves whose points are fetched ahead of their copy onto the near
    // list (a power of two): the points of a group's near leaves lie across
    // a few megabytes of tree order, mostly outside the core's cache.
    static constexpr uint32_t near_ahead = 16;
    // Room past the end of the cell arrays, the lists and the walk's stack:
    // the walk loads and stores whole vectors.
    static constexpr uint32_t vector_slack = 16;
    // Far cells at least this far (in the kernel's frame, where the cloud's
    // half extent is 1) are summed from one float a coordinate: rounding
    // moves their direction by < 2^-24 sqrt(3) / d = 1.6e-6 at most.
    static constexpr float distant_distance = 0.0625f;
    // A far cell is summed into the group's third-order local expansion
    // about the centre of the group's bounds, not pair by pair, when the
    // bounds' half diagonal is at most q times the distance from that centre
    // to the cell's centroid, q = expansion_ratio(theta) = min(theta, 0.5).
    // Its term is then within 2 q^4 / (1 - q) of the count times the unit
    // vector at each target (interaction_kernel.hpp; 0.25 at q = 0.5, against
    // the monopole's (sqrt(3) theta / 2)^2 = 0.19) and at most
    // 1 + q + q^2 / sqrt(3) + q^3 / 2 times the count long (1.71 at q = 0.5);
    // q -> 0 with theta. Measured at theta 0.5 (RMS relative force error
    // against the exact double sum, 400 targets of the benchmark's column;
    // its forces at 10^6 on two threads, a driver calling the tree, medians
    // of 4 runs interleaved):
    //                         10^4      10^5      10^6      10^6 forces
    //   second order, q 0.25  0.003603  0.004946  0.007065  305 ms
    //   third order,  q 0.4   0.003503  0.004905            278 ms
    //   third order,  q 0.5   0.003544  0.004913  0.007058  262 ms
    // The 3,000-point flame of test_accuracy: 0.00446 to 0.0045 (most of its
    // groups have too few cells to expand).
    static constexpr double max_expansion_ratio = 0.5;
    // A group with fewer cells for its expansion sums them pair by pair
    // (measured at 10^4 particles: 6% faster at theta 1.2, 1% at 0.5; no
    // change at 10^5 and 10^6).
    static constexpr uint32_t expansion_min_cells = 64;
    static double expansion_ratio(double theta);

    // Room for n particles, and the lists of one worker. Allocates.
    void reserve(uint32_t n);
    // Lists for `workers` workers (only grows). Allocates.
    void reserve_workers(uint32_t workers);
    // Build over positions [0, n) on `tasks`: the cells above task_points
    // points one at a time (each cell's passes over its points split into
    // fixed chunks run as tasks), the subtrees below them as tasks, each into
    // its own range of cells and groups. The same tree for the same
    // positions, for any number of workers. Points closer than eps are not
    // told apart.
    // Allocates nothing.
    static constexpr uint32_t task_points = 16384;  // most points a build task takes
    static constexpr uint32_t task_min = 2048;      // fewer: built where they are found
    void build(const double *x, const double *y, const double *z, uint32_t n, double eps,
               const TaskSystem &tasks = TaskSystem::serial());
    // The subtrees the last build left to tasks (tests).
    uint32_t build_tasks() const { return build_tasks_used_; }
    // The walk in vectors where the kernel is AVX-512's: on unless a test
    // turns it off to compare (not thread-safe against running walks).
    static void set_vector_walk(bool on);
    // The far cells the last add_forces summed into expansions (tests).
    uint64_t expanded_cells() const { return expanded_cells_; }
    // Add k * (the tree's sum of unit vectors) to v for every particle, on
    // `tasks` (reserve_workers(tasks.workers()) first); returns the cells the
    // walks visited and adds the particle pairs summed to *pairs. Both are
    // the same for any number of workers. The pairs (near particles and far
    // cells) are summed at `precision` (interaction_kernel.hpp: fast, each
    // pair's length within 2^-14, where the kernel is AVX-512's);
    // the expansions always in full.
    uint64_t add_forces(double k, double theta, double *vx, double *vy, double *vz,
                        uint64_t *pairs, const TaskSystem &tasks = TaskSystem::serial(),
                        Precision precision = Precision::full);

private:
    // A cell while it is built (in double); what is kept of it is in cells_.
    struct Cell {
        double c[3];            // centroid
        double lo[3], hi[3];    // bounds of its points
        double size;            // the largest side of the bounds
        uint32_t begin, end;    // its points: [begin, end) in tree order
        uint32_t first_child;   // children are cells[first_child .. + children)
        uint32_t children;      // 0: a leaf
    };
    // What the walks read of the cells, one array a field indexed by cell,
    // so that the children of a cell (side by side) are tested together, in
    // one vector where there is AVX-512: in the kernel's frame the centroid
    // (hi and lo parts), the bounds, size^2 and the particle count; then the
    // links. The acceptance test in float differs from double only for cells
    // within rounding of theta d. Every array has vector_slack entries more
    // than there are cells, for whole-vector loads.
    struct Cells {
        Buffer<float> c[3], cl[3], lo[3], hi[3], size2, count;
        Buffer<uint32_t> first_child, children, begin, end;
    };
    // Targets [begin, end) of tree order sharing the walk of `cell`.
    struct Group {
        uint32_t cell, begin, end;
    };
    // One worker's interaction lists and counts, on cache lines of its own:
    // the walk updates the counts all the time, and another worker's reads of
    // its own lists would otherwise share their line.
    struct alignas(64) Lists {
        FloatCloud near_points;  // particles of near leaves, weight 1
        FloatCloud far_points;   // centroids of far cells
        Buffer<float> far_w;  // their particle counts
        // Far cells beyond distant_distance: hi parts alone.
        Buffer<float> dx, dy, dz, dw;
        // Far cells far from the whole group too: summed into the group's
        // local expansion about `centre` (added to its targets at the end).
        FloatCloud exp_points;
        Buffer<float> exp_w;
        LocalExpansion expansion{};
        float centre[3] = {0, 0, 0};
        bool expanded = false;
        // The walk's stack: the cells to open and their depths.
        Buffer<uint32_t> stack;
        Buffer<uint8_t> stack_depth;
        // Near leaves found but not yet copied (a ring, oldest at
        // pending_first): their points are fetched when they are found and
        // copied near_ahead leaves later, in the same order.
        uint32_t pending_b[near_ahead] = {}, pending_e[near_ahead] = {};
        uint32_t pending = 0, pending_first = 0, pending_points = 0;
        uint32_t near = 0, far = 0, distant = 0, exp = 0;
        uint64_t visited = 0, pairs = 0, expanded_cells = 0;
    };
    // Where a build puts cells and groups: the next free of each.
    struct BuildAt {
        uint32_t cells, groups;
    };
    // A subtree left to a task by the top of the build: its root cell
    // (stored by the task), its points, its depth and whether it is within a
    // group already, and the ranges of cells and groups it fills.
    struct BuildTask {
        uint32_t index, begin, end;
        int depth, side;
        bool grouped;
        BuildAt at;            // the next free cell and group while it runs
        uint32_t group_begin;  // its first group
    };
    // side_of: which of the two sets of position and order arrays holds the
    // cell's points (a partition moves them to the other: no copy back).
    uint32_t build_cell(uint32_t index, uint32_t begin, uint32_t end, int depth, int side_of,
                        bool grouped, BuildAt &at, bool top);
    void add_groups(uint32_t cell, uint32_t begin, uint32_t end, BuildAt &at);
    // A top cell (more than task_points points) is summed and partitioned in
    // chunks of top_chunk points on the build's tasks: the same chunks, the
    // sums in the same order, for any number of workers.
    static constexpr uint32_t top_chunk = 8192;
    void stats(Cell &cell, int side_of, double sum[3], bool top);
    void partition(Cell &cell, int side_of, uint32_t counts[8], bool top);
    void scatter(uint32_t b, uint32_t e, int side_of, uint32_t fill[8]);
    struct alignas(64) ChunkStats {
        double sum[3], lo[3], hi[3];
        uint32_t counts[8];
    };
    Vector<ChunkStats> chunks_;  // room for n / top_chunk + 1
    const TaskSystem *build_on_ = nullptr;  // the tasks of the build running
    bool root_chunks_ = false;  // chunks_ hold the root's stats (build)
    const double *in_[3] = {nullptr, nullptr, nullptr};  // the root's points, until partitioned
    void store(uint32_t index, const Cell &cell);
    void force_on_group(const Group &g, double theta2, Lists &l, double *ox, double *oy,
                        double *oz) const;
    void force_on_group_avx512(const Group &g, double theta2, Lists &l, double *ox, double *oy,
                               double *oz) const;
    void add_leaves(const Group &g, uint32_t first, uint32_t mask, Lists &l, double *ox,
                    double *oy, double *oz) const;
    void add_near(const Group &g, uint32_t b, uint32_t e, Lists &l, double *ox, double *oy,
                  double *oz) const;
    void copy_pending(Lists &l) const;
    void drain(Lists &l) const;
    void flush(const Group &g, Lists &l, double *ox, double *oy, double *oz) const;
    void begin_group(const float centre[3], float rho2, Lists &l) const;
    void end_group(const Group &g, Lists &l, double *ox, double *oy, double *oz) const;

    double eps_ = 0;
    Precision precision_ = Precision::full;  // the pairs' of the add_forces running
    FloatFrame frame_{};
    uint32_t n_ = 0, groups_used_ = 0;
    Cells cells_;
    Buffer<Group> groups_;
    Vector<BuildTask> build_tasks_;  // room for n / task_min + 8
    Vector<uint32_t> task_order_;    // the tasks, largest first (as many)
    uint32_t build_tasks_used_ = 0;
    uint64_t expanded_cells_ = 0;
    // The original index of each tree slot (order_ after the build) and the
    // positions in tree order, in two sets (side 0: order_, px_, ...; 1:
    // order_tmp_, qx_, ...): a partition reads one and writes the other.
    Buffer<uint32_t> order_, order_tmp_;
    Buffer<double> px_, py_, pz_;
    Buffer<double> qx_, qy_, qz_;
    struct Side {
        uint32_t *order;
        double *x, *y, *z;
    };
    Side side(int s) {
        return s == 0 ? Side{order_.data(), px_.data(), py_.data(), pz_.data()}
                      : Side{order_tmp_.data(), qx_.data(), qy_.data(), qz_.data()};
    }
    Buffer<uint8_t> octant_;
    FloatCloud points_;                        // tree order, kernel frame
    Vector<Lists> lists_;
};

}  // namespace flame3d
