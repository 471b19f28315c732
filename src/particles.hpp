// The particle store: structure of arrays with a fixed capacity, reserved at
// creation. Particles are kept oldest first (births append, deaths remove
// keeping order), so the order is the order of identity.
//
// The live particles are a window [base, base + count) of each array's
// storage, seen from its start through a Column: x[0] is the oldest. Deaths
// are mostly the oldest, at the front, so removing them moves the window's
// start instead of the survivors (the survivors on the cheaper side of the
// dead move: none when the dead are the oldest, about a quarter of the
// particles when lifetimes are jittered by half); once the window has moved
// past its own length it is copied back to the storage's start, in parallel
// (the two do not overlap). The storage of the particles' own columns holds
// three times the capacity for that; only what the window has passed over is
// ever written (src/buffer.hpp). Before, every substep's deaths shifted every
// younger particle, on one thread: a fifth of a light step at 10^5 particles
// (docs/performance.md, "Scenes of light terms").
//
// The columns go back to the front in three pairs (x and y, z and birth,
// lifetime and id), each with its own window start, a pair a step where
// there is room (front_pairs), from stagger_min particles on: the step that
// copied all six had taken about twice a median step's time (10^6
// particles, buoyancy, one thread: 5.7 ms against 3.2 with lifetimes
// jittered; 4.1 against 3.2 a pair a step; docs/performance.md, "Steps in a
// row"), once a lifetime. The third capacity of room lets the last pair
// wait two steps and more after the first.
#pragma once
#include <algorithm>
#include <cstdint>
#include <cstring>
#include <vector>

#include "buffer.hpp"

namespace flame3d {

// One per-particle array, from the oldest live particle on.
template <class T>
class Column {
public:
    T &operator[](size_t i) const { return p_[i]; }
    T *data() const { return p_; }
    T *begin() const { return p_; }

private:
    friend struct ParticleStore;
    T *p_ = nullptr;
};

// Whether a particle of this birth and lifetime is dead at time t: its age has
// reached its lifetime (MODEL.md section 1). The one rule, for the store and
// both censuses (a NaN compares false: alive).
inline bool dead_at(double birth, double lifetime, double t) { return t - birth >= lifetime; }

// The dead among the live particles at one time, found by any pass that reads
// them (the substep's first, for the dead at its end), per worker, then
// merged: which and how many, so the removal visits only the span [first,
// last].
struct Deaths {
    uint32_t first = UINT32_MAX, last = 0, count = 0;
    void merge(const Deaths &o) {
        first = std::min(first, o.first);
        last = std::max(last, o.last);
        count += o.count;
    }
};

// The census: over [b, e), alive[i] = 0 where t - birth[i] >= lifetime[i]
// (dead at t), else 1, and which are dead and how many (src/census.cpp). The
// portable one counts without a branch (an integer count: a count in a
// double was a chain of additions, a quarter of the update's pass at 10^4
// when the census was in it), then, if any, finds the first and the last by
// scans that stop at them and marks only [first, last] one by one; the AVX2
// one does all in one pass, eight at a time. census_marks uses the AVX2 one
// where the CPU has it. All give the same results.
Deaths census_portable(const double *birth, const double *lifetime, uint8_t *alive, double t,
                       uint32_t b, uint32_t e);
Deaths census_avx2(const double *birth, const double *lifetime, uint8_t *alive, double t,
                   uint32_t b, uint32_t e);  // the portable one where there is no AVX2
bool census_avx2_available();
Deaths census_marks(const double *birth, const double *lifetime, uint8_t *alive, double t,
                    uint32_t b, uint32_t e);

// The columns a compaction moves, each from the window's start: all six, or
// one half of them (a removal's moves split between two workers, each
// moving its half: ParticleStore::compact), the other half's pointers null.
enum class ColumnHalf { both, positions, rest };  // positions x, y, z; rest birth, lifetime, id
struct CompactColumns {
    double *x, *y, *z, *birth, *lifetime;
    uint64_t *id;
};
// The moves of [lo, hi) of a compaction (ParticleStore::compact), each
// particle copied to the next place w, which moves on past a survivor only:
// from the top down (up: w the highest place left) or the bottom up (down:
// w the lowest); returns the next place. The portable ones a particle at a
// time; the AVX-512 ones eight (src/compact.cpp; the portable ones where the
// CPU lacks it), picked by compact_avx512_available(). The same places hold
// the same survivors after either.
inline void copy_particle(const CompactColumns &c, uint32_t from, uint32_t to) {
    if (c.x) { c.x[to] = c.x[from]; c.y[to] = c.y[from]; c.z[to] = c.z[from]; }
    if (c.birth) { c.birth[to] = c.birth[from]; c.lifetime[to] = c.lifetime[from]; c.id[to] = c.id[from]; }
}
inline uint32_t compact_up_portable(const CompactColumns &c, const uint8_t *alive, uint32_t lo, uint32_t hi,
                                    uint32_t w) {
    for (uint32_t i = hi; i-- > lo;) {
        copy_particle(c, i, w);
        w -= alive[i];
    }
    return w;
}
inline uint32_t compact_down_portable(const CompactColumns &c, const uint8_t *alive, uint32_t lo, uint32_t hi,
                                      uint32_t w) {
    for (uint32_t i = lo; i < hi; ++i) {
        copy_particle(c, i, w);
        w += alive[i];
    }
    return w;
}
uint32_t compact_up_avx512(const CompactColumns &c, const uint8_t *alive, uint32_t lo, uint32_t hi, uint32_t w);
uint32_t compact_down_avx512(const CompactColumns &c, const uint8_t *alive, uint32_t lo, uint32_t hi,
                             uint32_t w);
bool compact_avx512_available();

struct ParticleStore {
    // Per particle, live ones at [0, count).
    Column<double> x, y, z;    // position in the flame's frame
    Column<double> birth;      // time of birth, seconds
    Column<double> lifetime;   // T_p at birth
    Column<uint64_t> id;       // k: the draws of particle k are keyed by k
    // Scratch of a substep, per particle.
    // (Buffers: reserved, not written, beyond the live particles.)
    Buffer<double> vx, vy, vz; // dP/dt at the current stage
    Buffer<double> sx, sy, sz; // positions at a Runge-Kutta stage
    Buffer<double> ax, ay, az; // RK4's weighted sum of stage velocities
    uint32_t count = 0;
    uint32_t capacity = 0;

    // The columns point into the store's own storage: a move keeps them
    // right (a vector's buffer moves with it); a copy (bench/accuracy.cpp
    // copies simulations) points them into its own.
    ParticleStore() = default;
    ParticleStore(const ParticleStore &o) { copy_from(o); }
    ParticleStore &operator=(const ParticleStore &o) {
        if (this != &o) copy_from(o);
        return *this;
    }
    ParticleStore(ParticleStore &&) = default;
    ParticleStore &operator=(ParticleStore &&) = default;

    void reserve(uint32_t cap) {
        for (auto *v : {&vx, &vy, &vz, &sx, &sy, &sz, &ax, &ay, &az}) v->resize(cap);
        for (auto &v : store_) v.resize(size_t{room} * cap);
        store_id_.resize(size_t{room} * cap);
        alive_.resize(cap);
        capacity = cap;
        clear();
    }
    void clear() {
        count = 0;
        for (int p = 0; p < pairs; ++p) set_base(p, 0);
    }

    bool dead(uint32_t i, double t) const { return dead_at(birth[i], lifetime[i], t); }
    // The dead at time t among [b, e), and each particle there marked alive
    // or not for a removal (census_marks).
    Deaths census(double t, uint32_t b, uint32_t e) {
        return census_marks(birth.data(), lifetime.data(), alive_.data(), t, b, e);
    }

    // Removing the dead at time t that census() found and marked over [0,
    // count) (`d` merges its results), keeping order: the survivors before
    // the last dead move up to it and the window then starts after them, or
    // those after the first dead move down to it, whichever moves fewer.
    // Then compact(), then removed(). Two workers may each move half of the
    // columns (ColumnHalf): the simulation does so where many survivors move
    // (Simulation::pointwise_substep), the worker that took the census of
    // the oldest moving its columns (birth and lifetime, in its cache) and
    // the id, the other the positions (the other way round, the halves took
    // longer than one worker's whole: 10^6 particles, jitter 0.5, no force,
    // the CPUs far, a step 0.88 ms, against 0.80 unsplit and 0.55 this way
    // round). The marks could be read from birth and lifetime in compact()
    // itself, as the places it writes are never ones it has yet to read;
    // census() writes them in a parallel pass instead,
    // which took the serial compaction of 10^5 particles (jitter 0.5) from 71
    // to 61 us on one thread, 117 to 97 on two.
    struct Removal {
        Deaths d;
        bool up = true;
        uint32_t moves = 0;  // survivors to move: none when the dead are a block at the front (or the end)
        // The places compact() reads and writes, [lo, hi): empty when
        // nothing moves.
        uint32_t lo = 0, hi = 0;
    };
    Removal plan(const Deaths &d) const {
        Removal r;
        r.d = d;
        if (d.count == 0) return r;
        const uint32_t up = d.last + 1 - d.count, down = count - d.first - d.count;
        r.up = up <= down;
        r.moves = r.up ? up : down;
        if (r.moves > 0) {
            r.lo = r.up ? 0 : d.first;
            r.hi = r.up ? d.last + 1 : count;
        }
        return r;
    }
    // Every particle of the span is copied to the next place, which moves on
    // past a survivor only: no branch (a death among the oldest is random
    // when lifetimes are, and a branch on it missed half the time), and the
    // columns in one loop, so that the chain of places is walked once (eight
    // particles at a time where the CPU has AVX-512: src/compact.cpp, the
    // serial removal of 10^4 particles with lifetimes jittered by half about
    // 4 us of an 18 us step before). A dead one's copy is overwritten by the
    // next survivor or by the block that follows, or lies outside the window.
    //
    // before(b, e) runs on each piece of [lo, hi) just before the compaction
    // first reads it, the pieces covering it once: a pass over the particles
    // (the update) done there finds them in cache when they move.
    //
    // `half`: only those columns moved (ColumnHalf), the same places as
    // compacting all six; two workers each moving one half at once write
    // disjoint columns, and read the census' marks alone.
    template <class Before>
    void compact(const Removal &r, Before &&before, uint32_t piece = 2048, ColumnHalf half = ColumnHalf::both) {
        if (r.moves == 0) return;
        const uint8_t *a = alive_.data();
        const uint32_t first = r.d.first, last = r.d.last, dead = r.d.count;
        CompactColumns c{x.data(), y.data(), z.data(), birth.data(), lifetime.data(), id.data()};
        if (half == ColumnHalf::positions) c.birth = c.lifetime = nullptr, c.id = nullptr;
        if (half == ColumnHalf::rest) c.x = c.y = c.z = nullptr;
        const bool vector = compact_avx512_available() && !portable_compaction;
        if (r.up) {
            uint32_t w = last;  // the next place, from the top down
            for (uint32_t hi = last + 1; hi > first;) {
                const uint32_t lo = hi - first > piece ? hi - piece : first;
                before(lo, hi);
                w = vector ? compact_up_avx512(c, a, lo, hi, w) : compact_up_portable(c, a, lo, hi, w);
                hi = lo;
            }
            if (first > 0) before(0, first);
            shift(0, first, dead, half);  // [0, first): all alive
        } else {
            uint32_t w = first;
            for (uint32_t lo = first; lo <= last;) {
                const uint32_t hi = last + 1 - lo > piece ? lo + piece : last + 1;
                before(lo, hi);
                const uint32_t from = std::max(lo, first + 1);
                if (from < hi)
                    w = vector ? compact_down_avx512(c, a, from, hi, w) : compact_down_portable(c, a, from, hi, w);
                lo = hi;
            }
            if (last + 1 < count) before(last + 1, count);
            shift(last + 1, count - last - 1, -static_cast<int64_t>(dead), half);
        }
    }
    void compact(const Removal &r, ColumnHalf half = ColumnHalf::both) {
        compact(r, [](uint32_t, uint32_t) {}, 2048, half);
    }
    void removed(const Removal &r) {
        if (r.d.count == 0) return;
        if (r.up)
            for (int p = 0; p < pairs; ++p) set_base(p, base_[p] + r.d.count);
        count -= r.d.count;
    }
    // All on the calling thread.
    void remove_dead(double t) {
        const Removal r = plan(census(t, 0, count));
        compact(r);
        removed(r);
    }

    // The columns' pairs that go back to their storage's start after a
    // substep (bit p for pair p: 0 x and y, 1 z and birth, 2 lifetime and
    // id): every one whose window starts past two capacities (the next
    // births could run past its storage's end: a pair's storage holds three,
    // its window up to one); else, where `another` (then cleared: one a
    // step), the first whose window no longer overlaps its storage's start.
    // Copy [0, count) with move_to_front, in pieces and in parallel if
    // wanted, then call moved_to_front().
    unsigned front_pairs(bool &another) const {
        unsigned must = 0, may = 0;
        for (int p = 0; p < pairs; ++p) {
            if (base_[p] > size_t{room - 1} * capacity) must |= 1u << p;
            else if (base_[p] > 0 && base_[p] >= count) may |= 1u << p;
        }
        if (front_mode == 1) return must | may;
        if (must != 0 || !another || front_mode == 2 || may == 0) return must;
        another = false;
        // A small store's pairs all at once (stagger_min).
        return count < stagger_min && front_mode != 3 ? may : may & (~may + 1);  // the first
    }
    // Below this many particles the pairs go together: the copy of all six
    // columns is a tenth of a millisecond or less (10^5 particles, two
    // threads: 0.07 ms above a 0.03 ms step of births and deaths alone), and
    // three copies of a pair, each a job of its own, had cost more than half
    // as much each (the median step of births and deaths alone at 10^5, two
    // threads, 0.028 -> 0.036 to 0.050 ms, the mean the same).
    static constexpr uint32_t stagger_min = 1u << 18;
    // Tests: every pair that can go, as soon as it can (1), only those that
    // must (2), or a pair a step at any count (3), not as above (0): the
    // same particles any way.
    int front_mode = 0;
    void move_to_front(unsigned pair_mask, uint32_t b, uint32_t e) {
        for (int p = 0; p < pairs; ++p) {
            if ((pair_mask >> p & 1u) == 0) continue;
            for (int k = 2 * p; k < 2 * p + 2; ++k) {
                if (k < 5) std::memcpy(store_[k].data() + b, store_[k].data() + base_[p] + b, (e - b) * sizeof(double));
                else std::memcpy(store_id_.data() + b, store_id_.data() + base_[p] + b, (e - b) * sizeof(uint64_t));
            }
        }
    }
    void moved_to_front(unsigned pair_mask) {
        for (int p = 0; p < pairs; ++p)
            if (pair_mask >> p & 1u) set_base(p, 0);
    }
    static constexpr int pairs = 3;
    static constexpr uint32_t room = 3;  // a column's storage, in capacities
    uint32_t base(int pair) const { return base_[pair]; }
    // The portable compaction where the AVX-512 one would run (tests).
    bool portable_compaction = false;

private:
    Buffer<double> store_[5];  // x, y, z, birth, lifetime
    Buffer<uint64_t> store_id_;
    Buffer<uint8_t> alive_;  // census()'s marks, in the window's places
    uint32_t base_[pairs] = {0, 0, 0};  // each pair's window start

    void copy_from(const ParticleStore &o) {
        vx = o.vx; vy = o.vy; vz = o.vz;
        sx = o.sx; sy = o.sy; sz = o.sz;
        ax = o.ax; ay = o.ay; az = o.az;
        count = o.count;
        capacity = o.capacity;
        for (int k = 0; k < 5; ++k) store_[k] = o.store_[k];
        store_id_ = o.store_id_;
        alive_ = o.alive_;
        for (int p = 0; p < pairs; ++p) set_base(p, o.base_[p]);
    }
    void set_base(int pair, uint32_t b) {
        base_[pair] = b;
        Column<double> *c[5] = {&x, &y, &z, &birth, &lifetime};
        for (int k = 2 * pair; k < 2 * pair + 2; ++k) {
            if (k < 5) c[k]->p_ = store_[k].data() + b;
            else id.p_ = store_id_.data() + b;
        }
    }
    // Live [b, b + n) moved by `by` places (the ranges may overlap): the
    // columns of `half`.
    void shift(uint32_t b, uint32_t n, int64_t by, ColumnHalf half) {
        if (n == 0) return;
        if (half != ColumnHalf::rest)
            for (Column<double> *c : {&x, &y, &z})
                std::memmove(c->p_ + b + by, c->p_ + b, n * sizeof(double));
        if (half == ColumnHalf::positions) return;
        for (Column<double> *c : {&birth, &lifetime})
            std::memmove(c->p_ + b + by, c->p_ + b, n * sizeof(double));
        std::memmove(id.p_ + b + by, id.p_ + b, n * sizeof(uint64_t));
    }
};

}  // namespace flame3d
