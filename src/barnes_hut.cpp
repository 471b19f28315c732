#include "barnes_hut.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <utility>
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#include <immintrin.h>
#endif

namespace flame3d {

namespace {
// The depth limit only guards the recursion (the tight bounds halve each
// level); the walks' stacks hold at most 7 pending siblings a level.
constexpr int max_depth = 200;
// The walk's stack (in Lists, with each cell's depth): the walk takes two
// cells at a time only when they are as deep, so the depths never fall from
// the stack's bottom to its top, and a depth's cells are pushed only when
// none of that depth is left: at most 16 (two cells' children) a depth, and
// a vector's slack for the stores.
constexpr uint32_t stack_size = 16 * (max_depth + 1) + InteractionTree::vector_slack;
}  // namespace

namespace {
// The passes of a cell's build over points [b, e) of tree order, on local
// pointers (the octants' byte stores could alias anything else). The sums
// and bounds of the points:
void add_stats(const double *x, const double *y, const double *z, uint32_t b, uint32_t e,
               double sum[3], double lo[3], double hi[3]) {
    double s[3] = {sum[0], sum[1], sum[2]}, l[3] = {lo[0], lo[1], lo[2]}, h[3] = {hi[0], hi[1], hi[2]};
    for (uint32_t j = b; j < e; ++j) {
        const double p[3] = {x[j], y[j], z[j]};
        for (int a = 0; a < 3; ++a) {
            s[a] += p[a];
            l[a] = std::min(l[a], p[a]);
            h[a] = std::max(h[a], p[a]);
        }
    }
    for (int a = 0; a < 3; ++a) { sum[a] = s[a]; lo[a] = l[a]; hi[a] = h[a]; }
}
// Each point's octant around mid, counted into counts (zeroed first):
void find_octants(const double *x, const double *y, const double *z, const double mid[3],
                  uint32_t b, uint32_t e, uint8_t *oct, uint32_t counts[8]) {
    const double mx = mid[0], my = mid[1], mz = mid[2];
    uint32_t cnt[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (uint32_t j = b; j < e; ++j) {
        const uint8_t o = static_cast<uint8_t>((x[j] >= mx) | ((y[j] >= my) << 1) | ((z[j] >= mz) << 2));
        oct[j] = o;
        ++cnt[o];
    }
    std::copy_n(cnt, 8, counts);
}
}  // namespace

void InteractionTree::reserve(uint32_t n) {
    const size_t cells = 2 * static_cast<size_t>(n) + 1 + vector_slack;
    for (int a = 0; a < 3; ++a)
        for (auto *v : {&cells_.c[a], &cells_.cl[a], &cells_.lo[a], &cells_.hi[a]}) v->resize(cells);
    for (auto *v : {&cells_.size2, &cells_.count}) v->resize(cells);
    for (auto *v : {&cells_.first_child, &cells_.children, &cells_.begin, &cells_.end}) v->resize(cells);
    groups_.resize(n);
    build_tasks_.resize(n / task_min + 8);
    task_order_.resize(n / task_min + 8);
    for (auto *v : {&order_, &order_tmp_}) v->resize(n);
    for (auto *v : {&px_, &py_, &pz_, &qx_, &qy_, &qz_}) v->resize(n);
    points_.resize(n + vector_slack);  // whole blocks of a leaf's points are copied
    octant_.resize(n);
    chunks_.resize(n / top_chunk + 1);
    reserve_workers(1);
}

void InteractionTree::reserve_workers(uint32_t workers) {
    if (lists_.size() >= workers) return;
    // Built aside, so that a failed allocation leaves the tree as it was.
    Vector<Lists> lists(workers);
    for (Lists &l : lists) {
        l.near_points.resize(list_size + vector_slack);
        l.far_points.resize(list_size + vector_slack);
        l.far_w.resize(list_size + vector_slack);
        l.exp_points.resize(list_size + vector_slack);
        l.exp_w.resize(list_size + vector_slack);
        for (auto *v : {&l.dx, &l.dy, &l.dz, &l.dw}) v->resize(list_size + vector_slack);
        l.stack.resize(stack_size);
        l.stack_depth.resize(stack_size);
    }
    lists_.swap(lists);
}

void InteractionTree::build(const double *x, const double *y, const double *z, uint32_t n,
                            double eps, const TaskSystem &tasks) {
    n_ = n; eps_ = eps;
    groups_used_ = build_tasks_used_ = 0;
    if (n == 0) return;
    // The copy, and each chunk's sums and bounds (the root's stats when it
    // is a top cell, as top cells' are summed: in the same chunks), in
    // parallel; the bounds are exact, so they do not depend on the split.
    // A root of more than task_points points is partitioned straight from
    // the input (in_) into the tree's arrays: no copy.
    const uint32_t nc = (n + top_chunk - 1) / top_chunk;
    const bool copy = n <= task_points;
    tasks.parallel_for(nc, 1, [&](uint32_t cb, uint32_t ce, uint32_t) {
        for (uint32_t k = cb; k < ce; ++k) {
            const uint32_t b = k * top_chunk, e = std::min(n, b + top_chunk);
            if (copy)
                for (uint32_t i = b; i < e; ++i) {
                    order_[i] = i;
                    px_[i] = x[i]; py_[i] = y[i]; pz_[i] = z[i];
                }
            ChunkStats &st = chunks_[k];
            for (int a = 0; a < 3; ++a) { st.sum[a] = 0; st.lo[a] = INFINITY; st.hi[a] = -INFINITY; }
            add_stats(x, y, z, b, e, st.sum, st.lo, st.hi);
        }
    });
    in_[0] = copy ? nullptr : x;
    in_[1] = copy ? nullptr : y;
    in_[2] = copy ? nullptr : z;
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        lo[a] = chunks_[0].lo[a];
        hi[a] = chunks_[0].hi[a];
        for (uint32_t k = 1; k < nc; ++k) {
            lo[a] = std::min(lo[a], chunks_[k].lo[a]);
            hi[a] = std::max(hi[a], chunks_[k].hi[a]);
        }
    }
    root_chunks_ = !copy;  // the root is a top cell: its stats are the chunks'
    frame_ = FloatFrame::of_bounds(lo, hi, eps);
    // The top of the tree, a cell at a time (each in chunks on the tasks:
    // stats, partition); it leaves the subtrees of task_min to
    // task_points points to tasks and gives each the most cells (2m - 1 for
    // m points, as every inner cell has two children at least; the root's is
    // taken already) and groups (one a point) it can need, in order.
    BuildAt at{1, 0};
    build_on_ = &tasks;
    build_cell(0, 0, n, 0, 0, false, at, true);
    build_on_ = nullptr;
    const uint32_t top_groups = at.groups;
    for (uint32_t t = 0; t < build_tasks_used_; ++t) {
        BuildTask &bt = build_tasks_[t];
        const uint32_t m = bt.end - bt.begin;
        bt.at = at;
        bt.group_begin = at.groups;
        at.cells += 2 * m - 2;
        at.groups += m;
    }
    // The largest subtrees first, so that the workers finish together (each
    // task fills its own cells and groups: the order changes no bit). At 10^5
    // particles the top leaves a few dozen subtrees of 2,048 to 16,384 points.
    uint32_t *order = task_order_.data();
    for (uint32_t t = 0; t < build_tasks_used_; ++t) order[t] = t;
    std::sort(order, order + build_tasks_used_, [&](uint32_t a, uint32_t b) {
        const uint32_t ma = build_tasks_[a].end - build_tasks_[a].begin, mb = build_tasks_[b].end - build_tasks_[b].begin;
        return ma != mb ? ma > mb : a < b;
    });
    tasks.parallel_for(build_tasks_used_, 1, [&](uint32_t b, uint32_t e, uint32_t) {
        for (uint32_t t = b; t < e; ++t) {
            BuildTask &bt = build_tasks_[order[t]];
            build_cell(bt.index, bt.begin, bt.end, bt.depth, bt.side, bt.grouped, bt.at, false);
        }
    });
    // The tasks' groups after the top's, in task order, without the gaps.
    groups_used_ = top_groups;
    for (uint32_t t = 0; t < build_tasks_used_; ++t) {
        const BuildTask &bt = build_tasks_[t];
        for (uint32_t g = bt.group_begin; g < bt.at.groups; ++g) groups_[groups_used_++] = groups_[g];
    }
    // (Each leaf's points went into points_ as it was stored.)
}

// The walk's targets: at most group_size each, so a leaf of coincident
// points larger than that is cut into several groups of the same cell.
void InteractionTree::add_groups(uint32_t cell, uint32_t begin, uint32_t end, BuildAt &at) {
    for (uint32_t b = begin; b < end; b += group_size)
        groups_[at.groups++] = {cell, b, std::min(end, b + group_size)};
}


// The points' indices and positions from slot j of `side` to the next of
// its octant's, fill[octant] (advanced), on the other side; for the root
// straight from the input (in_, the identity order) onto side 0.
void InteractionTree::scatter(uint32_t b, uint32_t e, int side_of, uint32_t fill[8]) {
    const bool root = in_[0] != nullptr;
    const Side from = side(side_of), to = side(root ? 0 : 1 - side_of);
    const double *x = root ? in_[0] : from.x, *y = root ? in_[1] : from.y, *z = root ? in_[2] : from.z;
    double *qx = to.x, *qy = to.y, *qz = to.z;
    const uint8_t *oct = octant_.data();
    const uint32_t *from_order = from.order;
    uint32_t *to_order = to.order, f[8];
    std::copy_n(fill, 8, f);
    for (uint32_t j = b; j < e; ++j) {
        const uint32_t t = f[oct[j]]++;
        to_order[t] = root ? j : from_order[j];
        qx[t] = x[j]; qy[t] = y[j]; qz[t] = z[j];
    }
    std::copy_n(f, 8, fill);
}

// A cell's sums and bounds; a top cell's each chunk's in parallel, then the
// chunks' in order.
void InteractionTree::stats(Cell &cell, int side_of, double sum[3], bool top) {
    for (int a = 0; a < 3; ++a) { sum[a] = 0; cell.lo[a] = INFINITY; cell.hi[a] = -INFINITY; }
    const Side p = side(side_of);
    if (!top) {
        add_stats(p.x, p.y, p.z, cell.begin, cell.end, sum, cell.lo, cell.hi);
        return;
    }
    const uint32_t b0 = cell.begin, nc = (cell.end - b0 + top_chunk - 1) / top_chunk;
    // The root's chunks were summed with the copy (build).
    if (root_chunks_) root_chunks_ = false;
    else build_on_->parallel_for(nc, 1, [&](uint32_t cb, uint32_t ce, uint32_t) {
        for (uint32_t k = cb; k < ce; ++k) {
            ChunkStats &st = chunks_[k];
            for (int a = 0; a < 3; ++a) { st.sum[a] = 0; st.lo[a] = INFINITY; st.hi[a] = -INFINITY; }
            add_stats(p.x, p.y, p.z, b0 + k * top_chunk,
                      std::min(cell.end, b0 + (k + 1) * top_chunk), st.sum, st.lo, st.hi);
        }
    });
    for (uint32_t k = 0; k < nc; ++k)
        for (int a = 0; a < 3; ++a) {
            sum[a] += chunks_[k].sum[a];
            cell.lo[a] = std::min(cell.lo[a], chunks_[k].lo[a]);
            cell.hi[a] = std::max(cell.hi[a], chunks_[k].hi[a]);
        }
}

// Points [begin, end) of tree order by octant around the bounds' centre, kept
// in their order within an octant; counts[o] the points of octant o. The
// positions move with their indices, so every pass reads memory in order.
// A top cell's in chunks, each pass in parallel: each chunk's octants and
// counts, then where each chunk's points of each octant go (octant by
// octant, chunk by chunk: the same order as one chunk's), then the moves.
void InteractionTree::partition(Cell &cell, int side_of, uint32_t counts[8], bool top) {
    double mid[3];
    for (int a = 0; a < 3; ++a) mid[a] = 0.5 * (cell.lo[a] + cell.hi[a]);
    const uint32_t b0 = cell.begin, e0 = cell.end;
    const Side p = side(side_of);
    if (!top) {
        find_octants(p.x, p.y, p.z, mid, b0, e0, octant_.data(), counts);
        uint32_t fill[8], at = b0;
        for (int o = 0; o < 8; ++o) { fill[o] = at; at += counts[o]; }
        scatter(b0, e0, side_of, fill);
        return;
    }
    const uint32_t nc = (e0 - b0 + top_chunk - 1) / top_chunk;
    auto chunk_end = [&](uint32_t k) { return std::min(e0, b0 + (k + 1) * top_chunk); };
    const bool root = in_[0] != nullptr;
    const double *x = root ? in_[0] : p.x, *y = root ? in_[1] : p.y, *z = root ? in_[2] : p.z;
    build_on_->parallel_for(nc, 1, [&](uint32_t cb, uint32_t ce, uint32_t) {
        for (uint32_t k = cb; k < ce; ++k)
            find_octants(x, y, z, mid, b0 + k * top_chunk, chunk_end(k), octant_.data(),
                         chunks_[k].counts);
    });
    // Each chunk's counts become the first slot of its points of each octant.
    uint32_t at = b0;
    for (int o = 0; o < 8; ++o) {
        counts[o] = 0;
        for (uint32_t k = 0; k < nc; ++k) {
            const uint32_t c = chunks_[k].counts[o];
            chunks_[k].counts[o] = at;
            at += c;
            counts[o] += c;
        }
    }
    build_on_->parallel_for(nc, 1, [&](uint32_t cb, uint32_t ce, uint32_t) {
        for (uint32_t k = cb; k < ce; ++k)
            scatter(b0 + k * top_chunk, chunk_end(k), side_of, chunks_[k].counts);
    });
    if (root)
        for (auto &q : in_) q = nullptr;
}

uint32_t InteractionTree::build_cell(uint32_t index, uint32_t begin, uint32_t end, int depth,
                                     int side_of, bool grouped, BuildAt &at, bool top) {
    // The top of the build leaves a subtree of task_min to task_points points
    // to a task (build() runs them); smaller ones it builds where they are.
    if (top && end - begin <= task_points) {
        if (end - begin >= task_min) {
            build_tasks_[build_tasks_used_++] = {index, begin, end, depth, side_of, grouped, {0, 0}, 0};
            return index;
        }
        top = false;
    }
    Cell cell;
    cell.begin = begin;
    cell.end = end;
    cell.children = 0;
    cell.first_child = 0;
    double sum[3];
    stats(cell, side_of, sum, top);
    const double count = static_cast<double>(end - begin);
    cell.size = 0;
    for (int a = 0; a < 3; ++a) {
        cell.c[a] = sum[a] / count;
        cell.size = std::max(cell.size, cell.hi[a] - cell.lo[a]);
    }
    // A leaf: few points, or points that cannot be told apart.
    if (end - begin <= leaf_size || cell.size <= eps_ || depth >= max_depth) {
        if (in_[0]) {  // a root of coincident points: never partitioned
            for (uint32_t j = begin; j < end; ++j) {
                order_[j] = j;
                px_[j] = in_[0][j]; py_[j] = in_[1][j]; pz_[j] = in_[2][j];
            }
            for (auto &p : in_) p = nullptr;
        }
        store(index, cell);
        // Its points are in their final slots: into the kernel's frame, and
        // their order onto side 0 (add_forces reads order_).
        const Side p = side(side_of);
        for (uint32_t j = begin; j < end; ++j) points_.set(j, frame_, p.x[j], p.y[j], p.z[j]);
        if (side_of == 1) std::copy(p.order + begin, p.order + end, order_.begin() + begin);
        if (!grouped) add_groups(index, begin, end, at);
        return index;
    }
    if (!grouped && end - begin <= group_size) {
        add_groups(index, begin, end, at);
        grouped = true;
    }
    // Split at the centre of the bounds: the points at both ends of the
    // longest side fall on different sides, so there are at least two children.
    uint32_t counts[8];
    // The root's partition from the input writes side 0; any other, the
    // other side.
    const int child_side = in_[0] != nullptr ? 0 : 1 - side_of;
    partition(cell, side_of, counts, top);
    uint32_t children = 0;
    for (int o = 0; o < 8; ++o) children += counts[o] > 0;
    cell.first_child = at.cells;
    cell.children = children;
    at.cells += children;
    store(index, cell);
    uint32_t child = cell.first_child, from = begin;
    for (int o = 0; o < 8; ++o) {
        if (counts[o] == 0) continue;
        build_cell(child++, from, from + counts[o], depth + 1, child_side, grouped, at, top);
        from += counts[o];
    }
    return index;
}

void InteractionTree::store(uint32_t index, const Cell &cell) {
    Cells &c = cells_;
    for (int a = 0; a < 3; ++a) {
        frame_.split(cell.c[a], a, &c.c[a][index], &c.cl[a][index]);
        float unused;
        frame_.split(cell.lo[a], a, &c.lo[a][index], &unused);
        frame_.split(cell.hi[a], a, &c.hi[a][index], &unused);
    }
    const double s = cell.size * frame_.inv_scale;
    c.size2[index] = static_cast<float>(s * s);
    c.count[index] = static_cast<float>(cell.end - cell.begin);
    c.first_child[index] = cell.first_child;
    c.children[index] = cell.children;
    c.begin[index] = cell.begin;
    c.end[index] = cell.end;
}

namespace {
// The group's bounds, read by every test of its walk, and the centre of its
// expansion (the bounds' centre) with rho2, the squared half diagonal.
struct GroupBox {
    float lo[3], hi[3], c[3], rho2;
};
// Cell i as a monopole for every point of the group: its bounds apart from
// the group's, and it small against the distance from its centroid to the
// group's bounds (the nearest any target can be). Returns d^2 if so, else 0.
// force_on_group_avx512 does the same operations on the children at once.
//
// Below theta^2 = 1/3 the bounds' test is implied, so the walks skip it: if
// a cell's bounds (sides at most s, its centroid inside) met the group's at
// a point q, then d <= |centroid - q| <= sqrt(3) s, and s < theta d would
// need theta > 1/sqrt(3). The margin (0.33) covers the float rounding of the
// bounds, far below it.
constexpr float apart_implied_theta2 = 0.33f;
template <class Cells>
inline float far_enough(const Cells &c, uint32_t i, const GroupBox &g, float theta2, float eps2,
                        bool test_apart) {
    float d2 = 0;
    for (int a = 0; a < 3; ++a) {
        const float ca = c.c[a][i];
        const float t = std::max(std::max(g.lo[a] - ca, ca - g.hi[a]), 0.0f);
        d2 += t * t;
    }
    // | on ints rather than ||: no branches to mispredict.
    int apart = !test_apart;
    if (test_apart)
        for (int a = 0; a < 3; ++a)
            apart |= int{c.lo[a][i] > g.hi[a]} | int{c.hi[a][i] < g.lo[a]};
    const int far = apart & int{d2 > eps2} & int{c.size2[i] < theta2 * d2};
    return far ? d2 : 0.0f;
}
template <class Cells>
GroupBox group_box(const Cells &c, uint32_t cell) {
    GroupBox g;
    g.rho2 = 0;
    for (int a = 0; a < 3; ++a) {
        g.lo[a] = c.lo[a][cell];
        g.hi[a] = c.hi[a][cell];
        g.c[a] = 0.5f * (g.lo[a] + g.hi[a]);
        const float h = std::max(g.hi[a] - g.c[a], g.c[a] - g.lo[a]);
        g.rho2 += h * h;
    }
    return g;
}
// A far cell goes into the group's expansion when its centroid is at least
// rho / q from the expansion's centre, q = the expansion's ratio for theta.
// force_on_group_avx512 does the same operations.
inline bool expand(const float cc[3], const GroupBox &g, float q2) {
    float r2 = 0;
    for (int a = 0; a < 3; ++a) r2 += (cc[a] - g.c[a]) * (cc[a] - g.c[a]);
    return g.rho2 <= q2 * r2;
}
constexpr float distant2 = InteractionTree::distant_distance * InteractionTree::distant_distance;
}  // namespace

namespace {
std::atomic<bool> vector_walk{true};
}  // namespace
void InteractionTree::set_vector_walk(bool on) { vector_walk.store(on, std::memory_order_relaxed); }

double InteractionTree::expansion_ratio(double theta) {
    return std::min(theta, max_expansion_ratio);
}

// Sum the lists into the group's targets and empty them (the expansion's
// list into the expansion).
void InteractionTree::flush(const Group &g, Lists &l, double *ox, double *oy, double *oz) const {
    drain(l);
    const FloatPoints targets = points_.points(g.begin, g.end - g.begin);
    if (l.near > 0)
        interaction_sum(targets, l.near_points.points(0, l.near), frame_.eps2, ox, oy, oz,
                        precision_);
    if (l.far > 0)
        interaction_sum(targets, l.far_points.points(0, l.far, l.far_w.data()), frame_.eps2, ox,
                        oy, oz, precision_);
    if (l.distant > 0) {
        const FloatPoints d{l.dx.data(), l.dy.data(), l.dz.data(), nullptr, nullptr, nullptr,
                            l.dw.data(), l.distant};
        interaction_sum(targets, d, frame_.eps2, ox, oy, oz, precision_);
    }
    if (l.exp > 0) {
        expansion_add(l.exp_points.points(0, l.exp, l.exp_w.data()), l.centre, frame_.eps2,
                      l.expansion);
        l.expanded = true;
        l.expanded_cells += l.exp;
    }
    l.near = l.far = l.distant = l.exp = 0;
}

// The start and the end of a group's walk: the expansion emptied, then
// (after the last flush) added to the targets.
void InteractionTree::begin_group(const float centre[3], float rho2, Lists &l) const {
    l.expansion = LocalExpansion{};
    // Third order, scaled by the half diagonal (every expanded cell is at
    // least rho / q away).
    l.expansion.h = std::sqrt(static_cast<double>(rho2));
    l.expanded = false;
    for (int a = 0; a < 3; ++a) l.centre[a] = centre[a];
}
void InteractionTree::end_group(const Group &g, Lists &l, double *ox, double *oy, double *oz) const {
    // Few cells for the expansion (and none summed into it yet): their pairs
    // cost less than the expansion's evaluation at every target.
    if (!l.expanded && l.exp > 0 && l.exp < expansion_min_cells) {
        interaction_sum(points_.points(g.begin, g.end - g.begin),
                        l.exp_points.points(0, l.exp, l.exp_w.data()), frame_.eps2, ox, oy, oz,
                        precision_);
        l.exp = 0;
    }
    flush(g, l, ox, oy, oz);
    if (l.expanded)
        expansion_apply(l.expansion, l.centre, points_.points(g.begin, g.end - g.begin), ox, oy, oz);
}

// The oldest pending leaf's points onto the near list, as one block of
// vector_slack floats an array (the arrays have the room past their ends).
void InteractionTree::copy_pending(Lists &l) const {
    FloatCloud &n = l.near_points;
    const FloatCloud &p = points_;
    const uint32_t k = l.pending_first, b = l.pending_b[k], m = l.pending_e[k] - b;
    for (auto [to, from] : {std::pair{&n.x, &p.x}, {&n.y, &p.y}, {&n.z, &p.z},
                            {&n.xl, &p.xl}, {&n.yl, &p.yl}, {&n.zl, &p.zl}})
        std::memcpy(to->data() + l.near, from->data() + b, vector_slack * sizeof(float));
    l.near += m;
    l.pending_points -= m;
    l.pending_first = (k + 1) % near_ahead;
    --l.pending;
}
void InteractionTree::drain(Lists &l) const {
    while (l.pending > 0) copy_pending(l);
}

// Particles [b, e) of tree order onto the near list, flushing it when full:
// a leaf of at most leaf_size (vector_slack) points is fetched and queued
// (copied by copy_pending), so the list and its flushes are the same as if
// it were copied at once; a larger one (coincident points) is copied in
// parts that fill the list.
void InteractionTree::add_near(const Group &g, uint32_t b, uint32_t e, Lists &l, double *ox,
                               double *oy, double *oz) const {
    FloatCloud &n = l.near_points;
    const FloatCloud &p = points_;
    static_assert(leaf_size <= vector_slack, "a leaf's points fit one block");
    static_assert((near_ahead & (near_ahead - 1)) == 0, "a power of two");
    if (e - b <= vector_slack) {
        if (l.near + l.pending_points + (e - b) > list_size) flush(g, l, ox, oy, oz);
        for (const auto *a : {&p.x, &p.y, &p.z, &p.xl, &p.yl, &p.zl}) {
            __builtin_prefetch(a->data() + b);
            __builtin_prefetch(a->data() + e - 1);
        }
        if (l.pending == near_ahead) copy_pending(l);
        const uint32_t k = (l.pending_first + l.pending) % near_ahead;
        l.pending_b[k] = b;
        l.pending_e[k] = e;
        ++l.pending;
        l.pending_points += e - b;
        return;
    }
    drain(l);
    while (b < e) {
        if (l.near == list_size) flush(g, l, ox, oy, oz);
        const uint32_t m = std::min(e - b, list_size - l.near);
        for (auto [to, from] : {std::pair{&n.x, &p.x}, {&n.y, &p.y}, {&n.z, &p.z},
                                {&n.xl, &p.xl}, {&n.yl, &p.yl}, {&n.zl, &p.zl}})
            std::copy_n(from->begin() + b, m, to->begin() + l.near);
        l.near += m;
        b += m;
    }
}

// The near leaves among cells first + k, k the set bits of mask, in order.
void InteractionTree::add_leaves(const Group &g, uint32_t first, uint32_t mask, Lists &l,
                                 double *ox, double *oy, double *oz) const {
    const uint32_t nt = g.end - g.begin;
    for (; mask; mask &= mask - 1) {
        const uint32_t i = first + static_cast<uint32_t>(__builtin_ctz(mask));
        l.pairs += uint64_t{nt} * (cells_.end[i] - cells_.begin[i]);
        add_near(g, cells_.begin[i], cells_.end[i], l, ox, oy, oz);
    }
}

// The walk pops two cells and tests their children together: the far ones
// go to the expansion's, the distant or the far list in order, then the near
// leaves' particles, then the cells to open are pushed in order. Each list
// thus gets the same entries in the same order on both paths, and both flush
// at the same points (before two cells whose children might not fit), so
// the forces are the same bit for bit (test_tree_walks).
void InteractionTree::force_on_group(const Group &g, double theta2, Lists &l, double *ox,
                                     double *oy, double *oz) const {
    const Cells &c = cells_;
    const GroupBox box = group_box(c, g.cell);
    const float th2 = static_cast<float>(theta2), eps2 = frame_.eps2;
    const bool test_apart = !(th2 <= apart_implied_theta2);
    const float q = static_cast<float>(expansion_ratio(std::sqrt(theta2))), q2 = q * q;
    begin_group(box.c, box.rho2, l);
    uint32_t *const stack = l.stack.data();
    uint8_t *const depth = l.stack_depth.data();
    int top = 0;
    ++l.visited;
    if (c.children[0] == 0) {
        add_leaves(g, 0, 1, l, ox, oy, oz);
    } else {
        stack[top] = 0;
        depth[top++] = 0;
    }
    while (top > 0) {
        // Two cells at a time (the top of the stack, a, and the next, b, if
        // it is as deep), as in one vector of force_on_group_avx512: the far
        // children of a then b, then the near leaves of a then b, then the
        // cells to open.
        uint32_t first[2], n[2] = {0, 0};
        --top;
        const uint8_t d = depth[top];
        first[0] = c.first_child[stack[top]];
        n[0] = c.children[stack[top]];
        if (top > 0 && depth[top - 1] == d) {
            --top;
            first[1] = c.first_child[stack[top]];
            n[1] = c.children[stack[top]];
        }
        l.visited += n[0] + n[1];
        if (l.far > list_size - 16 || l.distant > list_size - 16 || l.exp > list_size - 16)
            flush(g, l, ox, oy, oz);
        uint32_t leaves[2] = {0, 0}, open[2] = {0, 0};
        for (int h = 0; h < 2; ++h)
            for (uint32_t k = 0; k < n[h]; ++k) {
                const uint32_t i = first[h] + k;
                const float d2 = far_enough(c, i, box, th2, eps2, test_apart);
                const float ci[3] = {c.c[0][i], c.c[1][i], c.c[2][i]};
                if (d2 > 0 && expand(ci, box, q2)) {
                    FloatCloud &f = l.exp_points;
                    f.x[l.exp] = ci[0]; f.y[l.exp] = ci[1]; f.z[l.exp] = ci[2];
                    f.xl[l.exp] = c.cl[0][i]; f.yl[l.exp] = c.cl[1][i]; f.zl[l.exp] = c.cl[2][i];
                    l.exp_w[l.exp++] = c.count[i];
                } else if (d2 >= distant2) {
                    l.dx[l.distant] = c.c[0][i]; l.dy[l.distant] = c.c[1][i]; l.dz[l.distant] = c.c[2][i];
                    l.dw[l.distant++] = c.count[i];
                } else if (d2 > 0) {
                    FloatCloud &f = l.far_points;
                    f.x[l.far] = c.c[0][i]; f.y[l.far] = c.c[1][i]; f.z[l.far] = c.c[2][i];
                    f.xl[l.far] = c.cl[0][i]; f.yl[l.far] = c.cl[1][i]; f.zl[l.far] = c.cl[2][i];
                    l.far_w[l.far++] = c.count[i];
                } else if (c.children[i] == 0) {
                    leaves[h] |= 1u << k;
                } else {
                    open[h] |= 1u << k;
                }
            }
        for (int h = 0; h < 2; ++h) add_leaves(g, first[h], leaves[h], l, ox, oy, oz);
        for (int h = 0; h < 2; ++h)
            for (uint32_t m = open[h]; m; m &= m - 1) {
                const uint32_t i = first[h] + static_cast<uint32_t>(__builtin_ctz(m));
                // Its children are read when it is popped: fetch them now.
                __builtin_prefetch(&c.c[0][c.first_child[i]]);
                stack[top] = i;
                depth[top++] = static_cast<uint8_t>(d + 1);
            }
    }
    end_group(g, l, ox, oy, oz);
}

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define FLAME_AVX512 __attribute__((target("avx512f")))
namespace {
// max(a, b) in the masked form: GCC 12 warns of the plain one's undefined
// pass-through operand.
FLAME_AVX512 inline __m512 max(__m512 a, __m512 b) { return _mm512_mask_max_ps(a, 0xFFFF, a, b); }
// The lanes of m, in order, at dst (which has room for 16).
FLAME_AVX512 inline void put(float *dst, __mmask16 m, __m512 v) {
    // The register form: on AMD's Zen 4 the compress to memory is microcode.
    _mm512_storeu_ps(dst, _mm512_maskz_compress_ps(m, v));
}
// The cells of mask m onto a list with lo parts and weights (dst: x, y, z,
// xl, yl, zl, w) of n entries.
FLAME_AVX512 inline void put_split(float *const dst[7], uint32_t &n, __mmask16 m, const __m512 cv[3],
                                    const __m512 cl[3], __m512 w) {
    for (int a = 0; a < 3; ++a) {
        put(dst[a] + n, m, cv[a]);
        put(dst[3 + a] + n, m, cl[a]);
    }
    put(dst[6] + n, m, w);
    n += static_cast<uint32_t>(__builtin_popcount(m));
}
}  // namespace

FLAME_AVX512 void InteractionTree::force_on_group_avx512(const Group &g, double theta2, Lists &l,
                                                         double *ox, double *oy, double *oz) const {
    // The arrays' addresses in locals: the stores into the lists could alias
    // the vectors' own pointers, which would be loaded again at every cell.
    const float *cc[3], *cl[3], *lo[3], *hi[3];
    for (int a = 0; a < 3; ++a) {
        cc[a] = cells_.c[a].data();
        cl[a] = cells_.cl[a].data();
        lo[a] = cells_.lo[a].data();
        hi[a] = cells_.hi[a].data();
    }
    const float *size2 = cells_.size2.data(), *count = cells_.count.data();
    const uint32_t *first_child = cells_.first_child.data(), *children = cells_.children.data();
    float *const dst_d[4] = {l.dx.data(), l.dy.data(), l.dz.data(), l.dw.data()};
    float *const dst_f[7] = {l.far_points.x.data(),  l.far_points.y.data(),  l.far_points.z.data(),
                             l.far_points.xl.data(), l.far_points.yl.data(), l.far_points.zl.data(),
                             l.far_w.data()};
    float *const dst_e[7] = {l.exp_points.x.data(),  l.exp_points.y.data(),  l.exp_points.z.data(),
                             l.exp_points.xl.data(), l.exp_points.yl.data(), l.exp_points.zl.data(),
                             l.exp_w.data()};
    const GroupBox box = group_box(cells_, g.cell);
    begin_group(box.c, box.rho2, l);
    const float qs = static_cast<float>(expansion_ratio(std::sqrt(theta2)));
    const __m512 q2 = _mm512_set1_ps(qs * qs), rho2 = _mm512_set1_ps(box.rho2);
    __m512 glo[3], ghi[3], gc[3];
    for (int a = 0; a < 3; ++a) {
        glo[a] = _mm512_set1_ps(box.lo[a]);
        ghi[a] = _mm512_set1_ps(box.hi[a]);
        gc[a] = _mm512_set1_ps(box.c[a]);
    }
    const bool test_apart = !(static_cast<float>(theta2) <= apart_implied_theta2);
    const __m512 th2 = _mm512_set1_ps(static_cast<float>(theta2)), eps2 = _mm512_set1_ps(frame_.eps2),
                 dist2 = _mm512_set1_ps(distant2), zero = _mm512_setzero_ps();
    uint32_t *const stack = l.stack.data();
    uint8_t *const depth = l.stack_depth.data();
    int top = 0;
    ++l.visited;
    if (children[0] == 0) {
        add_leaves(g, 0, 1, l, ox, oy, oz);
    } else {
        stack[top] = 0;
        depth[top++] = 0;
    }
    const __m512i lane8 = _mm512_set_epi32(7, 6, 5, 4, 3, 2, 1, 0, 7, 6, 5, 4, 3, 2, 1, 0);
    while (top > 0) {
        // Two cells at a time (b only if as deep as a): the children of a in
        // lanes 0-7, of b in 8-15.
        --top;
        const uint8_t d = depth[top];
        const uint32_t pa = stack[top], fa = first_child[pa], na = children[pa];
        uint32_t fb = fa, nb = 0;
        if (top > 0 && depth[top - 1] == d) {
            const uint32_t pb = stack[--top];
            fb = first_child[pb];
            nb = children[pb];
        }
        l.visited += na + nb;
        if (l.far > list_size - 16 || l.distant > list_size - 16 || l.exp > list_size - 16)
            flush(g, l, ox, oy, oz);
        const auto ma = static_cast<__mmask16>((1u << na) - 1u), mb = static_cast<__mmask16>((1u << nb) - 1u);
        const auto valid = static_cast<__mmask16>(ma | (mb << 8));
#define LOAD2(ptr) _mm512_maskz_shuffle_f32x4(0xffff, _mm512_maskz_loadu_ps(ma, (ptr) + fa), _mm512_maskz_loadu_ps(mb, (ptr) + fb), 0x44)
        __m512 d2 = zero, r2 = zero, cv[3];
        for (int a = 0; a < 3; ++a) {
            cv[a] = LOAD2(cc[a]);
            const __m512 t = max(max(_mm512_sub_ps(glo[a], cv[a]), _mm512_sub_ps(cv[a], ghi[a])), zero);
            d2 = _mm512_add_ps(d2, _mm512_mul_ps(t, t));
            const __m512 u = _mm512_sub_ps(cv[a], gc[a]);
            r2 = _mm512_add_ps(r2, _mm512_mul_ps(u, u));
        }
        __mmask16 apart = valid;
        if (test_apart) {
            apart = 0;
            for (int a = 0; a < 3; ++a)
                apart = static_cast<__mmask16>(
                    apart | _mm512_cmp_ps_mask(LOAD2(lo[a]), ghi[a], _CMP_GT_OQ) |
                    _mm512_cmp_ps_mask(LOAD2(hi[a]), glo[a], _CMP_LT_OQ));
        }
        const __mmask16 far =
            apart & valid & _mm512_cmp_ps_mask(d2, eps2, _CMP_GT_OQ) &
            _mm512_cmp_ps_mask(LOAD2(size2), _mm512_mul_ps(th2, d2), _CMP_LT_OQ);
        const __mmask16 expanded = far & _mm512_cmp_ps_mask(rho2, _mm512_mul_ps(q2, r2), _CMP_LE_OQ),
                        rest = far & ~expanded,
                        distant = rest & _mm512_cmp_ps_mask(d2, dist2, _CMP_GE_OQ), near_far = rest & ~distant;
        if (far) {
            const __m512 w = LOAD2(count);
            const __m512 cl2[3] = {LOAD2(cl[0]), LOAD2(cl[1]), LOAD2(cl[2])};
            if (expanded) put_split(dst_e, l.exp, expanded, cv, cl2, w);
            if (distant) {
                const uint32_t at = l.distant;
                for (int a = 0; a < 3; ++a) put(dst_d[a] + at, distant, cv[a]);
                put(dst_d[3] + at, distant, w);
                l.distant += static_cast<uint32_t>(__builtin_popcount(distant));
            }
            if (near_far) put_split(dst_f, l.far, near_far, cv, cl2, w);
        }
#undef LOAD2
        const __m512i ch = _mm512_maskz_shuffle_i32x4(0xffff, _mm512_maskz_loadu_epi32(ma, children + fa),
                                                _mm512_maskz_loadu_epi32(mb, children + fb), 0x44);
        const __mmask16 inner = valid & ~far & _mm512_cmp_epi32_mask(ch, _mm512_setzero_si512(), _MM_CMPINT_NE);
        const auto leaves = static_cast<uint32_t>(valid & ~far & ~inner);
        add_leaves(g, fa, leaves & 0xff, l, ox, oy, oz);
        add_leaves(g, fb, leaves >> 8, l, ox, oy, oz);
        if (inner) {
            const __m512i base = _mm512_mask_set1_epi32(_mm512_set1_epi32(static_cast<int>(fa)), 0xff00,
                                                        static_cast<int>(fb));
            const __m512i idx = _mm512_add_epi32(base, lane8);
            _mm512_storeu_si512(stack + top, _mm512_maskz_compress_epi32(inner, idx));
            const int pushed = __builtin_popcount(inner);
            // Their children are read when they are popped: fetch them now.
            for (int k = top; k < top + pushed; ++k) {
                depth[k] = static_cast<uint8_t>(d + 1);
                const uint32_t f = first_child[stack[k]];
                for (int a = 0; a < 3; ++a) __builtin_prefetch(cc[a] + f);
                __builtin_prefetch(size2 + f);
                __builtin_prefetch(children + f);
            }
            top += pushed;
        }
    }
    end_group(g, l, ox, oy, oz);
}
#undef FLAME_AVX512
#else
void InteractionTree::force_on_group_avx512(const Group &g, double theta2, Lists &l, double *ox,
                                            double *oy, double *oz) const {
    force_on_group(g, theta2, l, ox, oy, oz);
}
#endif

uint64_t InteractionTree::add_forces(double k, double theta, double *vx, double *vy, double *vz,
                                     uint64_t *pairs, const TaskSystem &tasks,
                                     Precision precision) {
    if (n_ == 0) return 0;
    precision_ = precision;
    const double theta2 = theta * theta;
    for (Lists &l : lists_) l.visited = l.pairs = l.expanded_cells = 0;
    // The walk in vectors where the kernel is (the same lists either way).
    const bool avx512 = interaction_kernel() == Kernel::avx512 && vector_walk.load(std::memory_order_relaxed);
    // A group's walk and sums are tens of microseconds: a few make a task.
    tasks.parallel_for(groups_used_, 4, [&](uint32_t b, uint32_t e, uint32_t worker) {
        Lists &l = lists_[worker];
        for (uint32_t i = b; i < e; ++i) {
            const Group &g = groups_[i];
            double ox[group_size] = {}, oy[group_size] = {}, oz[group_size] = {};
            if (avx512) force_on_group_avx512(g, theta2, l, ox, oy, oz);
            else force_on_group(g, theta2, l, ox, oy, oz);
            // The velocities are scattered: fetch them ahead.
            constexpr uint32_t ahead = 16;
            for (uint32_t j = g.begin; j < std::min(g.end, g.begin + ahead); ++j) {
                const uint32_t p = order_[j];
                __builtin_prefetch(vx + p, 1);
                __builtin_prefetch(vy + p, 1);
                __builtin_prefetch(vz + p, 1);
            }
            for (uint32_t j = g.begin; j < g.end; ++j) {
                if (j + ahead < g.end) {
                    const uint32_t q = order_[j + ahead];
                    __builtin_prefetch(vx + q, 1);
                    __builtin_prefetch(vy + q, 1);
                    __builtin_prefetch(vz + q, 1);
                }
                const uint32_t p = order_[j];
                vx[p] += k * ox[j - g.begin];
                vy[p] += k * oy[j - g.begin];
                vz[p] += k * oz[j - g.begin];
            }
        }
    });
    uint64_t visited = 0;
    expanded_cells_ = 0;
    for (const Lists &l : lists_) {
        visited += l.visited;
        expanded_cells_ += l.expanded_cells;
        *pairs += l.pairs;
    }
    return visited;
}

}  // namespace flame3d
