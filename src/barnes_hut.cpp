#include "barnes_hut.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace flame3d {

namespace {
// The depth limit only guards the recursion (the tight bounds halve each
// level); the walks' stacks hold at most 7 pending siblings a level.
constexpr int max_depth = 200;
}  // namespace

void InteractionTree::reserve(uint32_t n) {
    const size_t cells = 2 * static_cast<size_t>(n) + 1;
    nodes_.resize(cells);
    centroid_lo_.resize(3 * cells);
    groups_.resize(n);
    build_tasks_.resize(n / task_min + 8);
    for (auto *v : {&order_, &order_tmp_}) v->resize(n);
    for (auto *v : {&px_, &py_, &pz_, &qx_, &qy_, &qz_}) v->resize(n);
    points_.resize(n);
    octant_.resize(n);
    reserve_workers(1);
}

void InteractionTree::reserve_workers(uint32_t workers) {
    if (lists_.size() >= workers) return;
    // Built aside, so that a failed allocation leaves the tree as it was.
    std::vector<Lists> lists(workers);
    for (Lists &l : lists) {
        l.near_points.resize(list_size);
        l.far_points.resize(list_size);
        l.far_w.resize(list_size);
        for (auto *v : {&l.dx, &l.dy, &l.dz, &l.dw}) v->resize(list_size);
    }
    lists_.swap(lists);
}

void InteractionTree::build(const double *x, const double *y, const double *z, uint32_t n,
                            double eps, const TaskSystem &tasks) {
    n_ = n; eps_ = eps;
    groups_used_ = build_tasks_used_ = 0;
    if (n == 0) return;
    // The copy and the bounds in parallel: minima and maxima are exact, so
    // the bounds do not depend on the split.
    struct alignas(64) Bounds {
        double lo[3], hi[3];
    };
    Bounds part[TaskSystem::max_workers];
    for (uint32_t w = 0; w < tasks.workers(); ++w)
        part[w] = {{x[0], y[0], z[0]}, {x[0], y[0], z[0]}};
    tasks.parallel_for(n, 4096, [&](uint32_t b, uint32_t e, uint32_t worker) {
        Bounds &bd = part[worker];
        for (uint32_t i = b; i < e; ++i) {
            order_[i] = i;
            px_[i] = x[i]; py_[i] = y[i]; pz_[i] = z[i];
            const double p[3] = {x[i], y[i], z[i]};
            for (int a = 0; a < 3; ++a) {
                bd.lo[a] = std::min(bd.lo[a], p[a]);
                bd.hi[a] = std::max(bd.hi[a], p[a]);
            }
        }
    });
    double lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        lo[a] = part[0].lo[a];
        hi[a] = part[0].hi[a];
        for (uint32_t w = 1; w < tasks.workers(); ++w) {
            lo[a] = std::min(lo[a], part[w].lo[a]);
            hi[a] = std::max(hi[a], part[w].hi[a]);
        }
    }
    frame_ = FloatFrame::of_bounds(lo, hi, eps);
    // The top of the tree, serially; it leaves the subtrees of task_min to
    // task_points points to tasks and gives each the most cells (2m - 1 for
    // m points, as every inner cell has two children at least; the root's is
    // taken already) and groups (one a point) it can need, in order.
    BuildAt at{1, 0};
    build_cell(0, 0, n, 0, false, at, true);
    const uint32_t top_groups = at.groups;
    for (uint32_t t = 0; t < build_tasks_used_; ++t) {
        BuildTask &bt = build_tasks_[t];
        const uint32_t m = bt.end - bt.begin;
        bt.at = at;
        bt.group_begin = at.groups;
        at.cells += 2 * m - 2;
        at.groups += m;
    }
    tasks.parallel_for(build_tasks_used_, 1, [&](uint32_t b, uint32_t e, uint32_t) {
        for (uint32_t t = b; t < e; ++t) {
            BuildTask &bt = build_tasks_[t];
            build_cell(bt.index, bt.begin, bt.end, bt.depth, bt.grouped, bt.at, false);
        }
    });
    // The tasks' groups after the top's, in task order, without the gaps.
    groups_used_ = top_groups;
    for (uint32_t t = 0; t < build_tasks_used_; ++t) {
        const BuildTask &bt = build_tasks_[t];
        for (uint32_t g = bt.group_begin; g < bt.at.groups; ++g) groups_[groups_used_++] = groups_[g];
    }
    tasks.parallel_for(n, 4096, [&](uint32_t b, uint32_t e, uint32_t) {
        for (uint32_t j = b; j < e; ++j) points_.set(j, frame_, px_[j], py_[j], pz_[j]);
    });
}

// The walk's targets: at most group_size each, so a leaf of coincident
// points larger than that is cut into several groups of the same cell.
void InteractionTree::add_groups(uint32_t cell, uint32_t begin, uint32_t end, BuildAt &at) {
    for (uint32_t b = begin; b < end; b += group_size)
        groups_[at.groups++] = {cell, b, std::min(end, b + group_size)};
}

// Points [begin, end) of tree order by octant around the bounds' centre, kept
// in their order within an octant; counts[o] the points of octant o. The
// positions move with their indices, so every pass reads memory in order.
void InteractionTree::partition(Cell &cell, uint32_t counts[8]) {
    double mid[3];
    for (int a = 0; a < 3; ++a) mid[a] = 0.5 * (cell.lo[a] + cell.hi[a]);
    std::fill_n(counts, 8, 0u);
    for (uint32_t j = cell.begin; j < cell.end; ++j) {
        const uint8_t o = static_cast<uint8_t>((px_[j] >= mid[0]) | ((py_[j] >= mid[1]) << 1) |
                                               ((pz_[j] >= mid[2]) << 2));
        octant_[j] = o;
        ++counts[o];
    }
    uint32_t fill[8], at = cell.begin;
    for (int o = 0; o < 8; ++o) { fill[o] = at; at += counts[o]; }
    for (uint32_t j = cell.begin; j < cell.end; ++j) {
        const uint32_t to = fill[octant_[j]]++;
        order_tmp_[to] = order_[j];
        qx_[to] = px_[j]; qy_[to] = py_[j]; qz_[to] = pz_[j];
    }
    const uint32_t b = cell.begin, e = cell.end;
    std::copy(order_tmp_.begin() + b, order_tmp_.begin() + e, order_.begin() + b);
    std::copy(qx_.begin() + b, qx_.begin() + e, px_.begin() + b);
    std::copy(qy_.begin() + b, qy_.begin() + e, py_.begin() + b);
    std::copy(qz_.begin() + b, qz_.begin() + e, pz_.begin() + b);
}

uint32_t InteractionTree::build_cell(uint32_t index, uint32_t begin, uint32_t end, int depth,
                                     bool grouped, BuildAt &at, bool top) {
    // The top of the build leaves a subtree of task_min to task_points points
    // to a task (build() runs them); smaller ones it builds where they are.
    if (top && end - begin <= task_points) {
        if (end - begin >= task_min) {
            build_tasks_[build_tasks_used_++] = {index, begin, end, depth, grouped, {0, 0}, 0};
            return index;
        }
        top = false;
    }
    Cell cell;
    cell.begin = begin;
    cell.end = end;
    cell.children = 0;
    cell.first_child = 0;
    double sum[3] = {0, 0, 0};
    for (int a = 0; a < 3; ++a) { cell.lo[a] = INFINITY; cell.hi[a] = -INFINITY; }
    for (uint32_t j = begin; j < end; ++j) {
        const double p[3] = {px_[j], py_[j], pz_[j]};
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
    // A leaf: few points, or points that cannot be told apart.
    if (end - begin <= leaf_size || cell.size <= eps_ || depth >= max_depth) {
        store(index, cell);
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
    partition(cell, counts);
    uint32_t children = 0;
    for (int o = 0; o < 8; ++o) children += counts[o] > 0;
    cell.first_child = at.cells;
    cell.children = children;
    at.cells += children;
    store(index, cell);
    uint32_t child = cell.first_child, from = begin;
    for (int o = 0; o < 8; ++o) {
        if (counts[o] == 0) continue;
        build_cell(child++, from, from + counts[o], depth + 1, grouped, at, top);
        from += counts[o];
    }
    return index;
}

void InteractionTree::store(uint32_t index, const Cell &cell) {
    Node &n = nodes_[index];
    for (int a = 0; a < 3; ++a) {
        frame_.split(cell.c[a], a, &n.c[a], &centroid_lo_[3 * size_t{index} + a]);
        float unused;
        frame_.split(cell.lo[a], a, &n.lo[a], &unused);
        frame_.split(cell.hi[a], a, &n.hi[a], &unused);
    }
    const double s = cell.size * frame_.inv_scale;
    n.size2 = static_cast<float>(s * s);
    n.count = static_cast<float>(cell.end - cell.begin);
    n.first_child = cell.first_child;
    n.children = cell.children;
    n.begin = cell.begin;
    n.end = cell.end;
}

namespace {
// The cell as a monopole for every point of group cell g: g's bounds apart
// from c's, and c small against the distance from its centroid to g's
// bounds (the nearest any target can be).
// Returns d^2 if so, else 0.
template <class Node>
inline float far_enough(const Node &c, const Node &g, float theta2, float eps2) {
    float d2 = 0;
    bool apart = false;
    for (int a = 0; a < 3; ++a) {
        const float t = std::max(std::max(g.lo[a] - c.c[a], c.c[a] - g.hi[a]), 0.0f);
        d2 += t * t;
        // | rather than ||: no branches to mispredict.
        apart = apart | (c.lo[a] > g.hi[a]) | (c.hi[a] < g.lo[a]);
    }
    const bool far = apart & (d2 > eps2) & (c.size2 < theta2 * d2);
    return far ? d2 : 0.0f;
}
}  // namespace

// Sum the lists into the group's targets and empty them.
void InteractionTree::flush(const Group &g, Lists &l, double *ox, double *oy, double *oz) const {
    const FloatPoints targets = points_.points(g.begin, g.end - g.begin);
    if (l.near > 0)
        interaction_sum(targets, l.near_points.points(0, l.near), frame_.eps2, ox, oy, oz);
    if (l.far > 0)
        interaction_sum(targets, l.far_points.points(0, l.far, l.far_w.data()), frame_.eps2, ox,
                        oy, oz);
    if (l.distant > 0) {
        const FloatPoints d{l.dx.data(), l.dy.data(), l.dz.data(), nullptr, nullptr, nullptr,
                            l.dw.data(), l.distant};
        interaction_sum(targets, d, frame_.eps2, ox, oy, oz);
    }
    l.near = l.far = l.distant = 0;
}

// Particles [b, e) of tree order onto the near list, flushing it when full.
void InteractionTree::add_near(const Group &g, uint32_t b, uint32_t e, Lists &l, double *ox,
                               double *oy, double *oz) const {
    FloatCloud &n = l.near_points;
    const FloatCloud &p = points_;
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

void InteractionTree::force_on_group(const Group &g, double theta2, Lists &l, double *ox,
                                     double *oy, double *oz) {
    const Node &gn = nodes_[g.cell];
    const uint32_t nt = g.end - g.begin;
    const float th2 = static_cast<float>(theta2), eps2 = frame_.eps2;
    // The stack holds cells to open; their children are tested together
    // (they lie side by side in memory).
    uint32_t stack[8 * (max_depth + 2)];
    int top = 0;
    ++l.visited;
    if (nodes_[0].children == 0) add_near(g, nodes_[0].begin, nodes_[0].end, l, ox, oy, oz);
    else stack[top++] = 0;
    if (nodes_[0].children == 0) l.pairs += uint64_t{nt} * (nodes_[0].end - nodes_[0].begin);
    while (top > 0) {
        const Node &parent = nodes_[stack[--top]];
        for (uint32_t i = parent.first_child; i < parent.first_child + parent.children; ++i) {
            const Node &c = nodes_[i];
            ++l.visited;
            const float d2 = far_enough(c, gn, th2, eps2);
            if (d2 >= distant_distance * distant_distance) {
                if (l.distant == list_size) flush(g, l, ox, oy, oz);
                l.dx[l.distant] = c.c[0]; l.dy[l.distant] = c.c[1]; l.dz[l.distant] = c.c[2];
                l.dw[l.distant++] = c.count;
            } else if (d2 > 0) {
                if (l.far == list_size) flush(g, l, ox, oy, oz);
                FloatCloud &f = l.far_points;
                const float *lo = &centroid_lo_[3 * size_t{i}];
                f.x[l.far] = c.c[0]; f.y[l.far] = c.c[1]; f.z[l.far] = c.c[2];
                f.xl[l.far] = lo[0]; f.yl[l.far] = lo[1]; f.zl[l.far] = lo[2];
                l.far_w[l.far++] = c.count;
            } else if (c.children == 0) {
                l.pairs += uint64_t{nt} * (c.end - c.begin);
                add_near(g, c.begin, c.end, l, ox, oy, oz);
            } else {
                // Its children are read when it is popped: fetch them now.
                __builtin_prefetch(&nodes_[c.first_child]);
                __builtin_prefetch(&nodes_[c.first_child] + 4);
                stack[top++] = i;
            }
        }
    }
    flush(g, l, ox, oy, oz);
}

uint64_t InteractionTree::add_forces(double k, double theta, double *vx, double *vy, double *vz,
                                     uint64_t *pairs, const TaskSystem &tasks) {
    if (n_ == 0) return 0;
    const double theta2 = theta * theta;
    for (Lists &l : lists_) l.visited = l.pairs = 0;
    // A group's walk and sums are tens of microseconds: a few make a task.
    tasks.parallel_for(groups_used_, 4, [&](uint32_t b, uint32_t e, uint32_t worker) {
        Lists &l = lists_[worker];
        for (uint32_t i = b; i < e; ++i) {
            const Group &g = groups_[i];
            double ox[group_size] = {}, oy[group_size] = {}, oz[group_size] = {};
            force_on_group(g, theta2, l, ox, oy, oz);
            for (uint32_t j = g.begin; j < g.end; ++j) {
                const uint32_t p = order_[j];
                vx[p] += k * ox[j - g.begin];
                vy[p] += k * oy[j - g.begin];
                vz[p] += k * oz[j - g.begin];
            }
        }
    });
    uint64_t visited = 0;
    for (const Lists &l : lists_) {
        visited += l.visited;
        *pairs += l.pairs;
    }
    return visited;
}

}  // namespace flame3d
