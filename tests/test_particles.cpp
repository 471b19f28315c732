// Particles (MODEL.md sections 1 and 3): emission at exact times on the grid,
// buoyancy's closed form, deaths at exact age, steady counts, capacity,
// identity-keyed draws.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>
extern "C" {
#include "check.h"
}
#include "buoyancy.hpp"
#include "color.hpp"
#include "emitter.hpp"
#include "scenes.hpp"
#include "simulation.hpp"

using namespace flame3d;

// Births at k / rate: after 1 s at 192/s, particles 0..191 were born.
static void test_emission_count(void **) {
    Scene s = test::quiet_scene();
    s.params[FLAME_PARAM_EMIT_RATE] = 192;
    Simulation sim(s, 1, 1000);
    for (int i = 0; i < 24; ++i) sim.step(1.0 / 24);
    assert_int_equal(sim.emitted(), 192);
    assert_int_equal(sim.particles().count, 192);
    for (uint32_t i = 0; i < 192; ++i) {
        assert_int_equal(sim.particles().id[i], i);
        assert_true(sim.particles().birth[i] == i / 192.0);
    }
}

// Jitter 0 and no forces: particle k sits on grid point k mod N^2.
static void test_grid_positions(void **) {
    Scene s = test::quiet_scene();
    Params &p = s.params;
    p[FLAME_PARAM_EMIT_RATE] = 100;
    p[FLAME_PARAM_EMIT_GRID] = 3;
    p[FLAME_PARAM_EMIT_SIZE] = 0.3;
    p[FLAME_PARAM_EMIT_JITTER] = 0;
    s.emitters[0].centre = {1, 2, 3};
    Simulation sim(s, 1, 1000);
    sim.step(0.5);
    const ParticleStore &ps = sim.particles();
    assert_int_equal(ps.count, 50);
    for (uint32_t i = 0; i < ps.count; ++i) {
        const uint64_t g = ps.id[i] % 9;
        assert_near(ps.x[i], 1 + (static_cast<double>(g % 3) - 1) * 0.1, 1e-15);
        assert_near(ps.z[i], 3 + (static_cast<double>(g / 3) - 1) * 0.1, 1e-15);
        assert_true(ps.y[i] == 2.0);
    }
    // With jitter, each point stays inside its cell.
    p[FLAME_PARAM_EMIT_JITTER] = 1;
    for (uint64_t k = 0; k < 900; ++k) {
        const Vec3 q = Emitter::birth(s, Emitter::spec(s, 0), 5, k, k).position;
        const uint64_t g = k % 9;
        const double cx = 1 + (static_cast<double>(g % 3) - 1) * 0.1;
        const double cz = 3 + (static_cast<double>(g / 3) - 1) * 0.1;
        assert_true(std::fabs(q.x - cx) <= 0.05 && std::fabs(q.z - cz) <= 0.05);
    }
}

// Buoyancy alone: dy/dt = k e_max exp(t/T - 1), so y(t) = k e_max T
// (exp(t/T - 1) - exp(-1)). Euler's y_n is the left Riemann sum, exactly, and
// its error against the integral halves with h.
static void test_buoyancy_closed_form(void **) {
    const double k = 2.0, e_max = 1.5, T = 1.0, t = 0.8;
    double err[2];
    int run = 0;
    for (double h : {1e-3, 5e-4}) {
        Scene s = test::quiet_scene();
        s.params[FLAME_PARAM_BUOYANCY_K] = k;
        s.params[FLAME_PARAM_TEMPERATURE_MAX] = e_max;
        s.params[FLAME_PARAM_PARTICLE_LIFETIME] = T;
        s.params[FLAME_PARAM_SIM_MAX_SUBSTEP] = h;
        Simulation sim(s, 1, 16);
        sim.step(t);
        assert_int_equal(sim.particles().count, 1);
        const double y = sim.particles().y[0];
        const int n = static_cast<int>(std::lround(t / h));
        double riemann = 0;
        for (int i = 0; i < n; ++i) riemann += h * k * e_max * std::exp(t * i / n / T - 1.0);
        assert_near(y, riemann, 1e-12);
        const double exact = k * e_max * T * (std::exp(t / T - 1.0) - std::exp(-1.0));
        err[run++] = exact - y;
        assert_near(y, exact, 2e-3);
    }
    assert_near(err[0] / err[1], 2.0, 0.01);
}

// The temperature curves: the paper's rises from e_max/e to e_max; the fade
// curve follows it, then reaches 0 at death.
static void test_temperature_curves(void **) {
    assert_near(temperature(temperature_paper, 2.0, 0.0, 1.0), 2.0 / M_E, 1e-15);
    assert_near(temperature(temperature_paper, 2.0, 1.0, 1.0), 2.0, 1e-15);
    assert_near(temperature(temperature_fade, 2.0, 0.0, 1.0), 2.0 / M_E, 1e-15);
    assert_near(temperature(temperature_fade, 2.0, 1.0, 1.0), 0.0, 1e-15);
    assert_near(temperature(temperature_fade, 2.0, 0.999, 1.0), 0.0, 0.01);
    const ColorRamp identity;
    assert_near(particle_color(identity, 0, 0.8, 0.5, 1.0), 0.4, 1e-15);
    assert_near(particle_color(identity, 1, 0.8, 3.0, 1.0), 0.8, 0);
    // A ramp: blue when cool, white when hot, flat outside its stops.
    ColorRamp r;
    r.count = 3;
    r.stops[0] = {0.2, {0.0, 0.0, 1.0}};
    r.stops[1] = {0.6, {0.5, 0.5, 1.0}};
    r.stops[2] = {1.0, {1.0, 1.0, 1.0}};
    assert_near(particle_color(r, 2, 0.5, 0.0, 1.0), 0.5, 0);
    assert_near(particle_color(r, 0, 0.5, 0.4, 1.0), 0.125, 1e-15);
    assert_near(particle_color(r, 0, 0.5, 5.0, 1.0), 0.5, 0);
}

// A particle of lifetime T lives on (birth, birth + T) exactly, whatever the
// substep: a death inside a substep is not moved to a step boundary.
static void test_death_at_exact_age(void **) {
    Scene s = test::quiet_scene();
    s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 0.25;
    Simulation a(s, 1, 16);
    a.step(0.2499);
    assert_int_equal(a.particles().count, 1);
    a.step(0.0001);
    assert_int_equal(a.particles().count, 0);
    // A death at 0.25 inside a substep of 0.1: gone after the substep at 0.3,
    // alive after the one ending at 0.2.
    s.params[FLAME_PARAM_SIM_MAX_SUBSTEP] = 0.1;
    Simulation b(s, 1, 16);
    b.step(0.2);
    assert_int_equal(b.particles().count, 1);
    b.step(0.1);
    assert_int_equal(b.particles().count, 0);
}

// Steady state: the live count is rate x lifetime at every time after one
// lifetime (births and deaths are exact, so +-1 at a boundary).
static void test_steady_count(void **) {
    Scene s = test::quiet_scene();
    s.params[FLAME_PARAM_EMIT_RATE] = 240;
    s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 0.5;
    Simulation sim(s, 1, 1000);
    sim.step(0.5);
    for (int i = 0; i < 100; ++i) {
        sim.step(0.0137);
        assert_true(sim.particles().count >= 119 && sim.particles().count <= 121);
    }
    // With random lifetimes the mean stays rate x lifetime.
    s.params[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = 1.0;
    Simulation j(s, 1, 1000);
    j.step(1.0);
    double sum = 0;
    for (int i = 0; i < 400; ++i) {
        j.step(0.01);
        sum += j.particles().count;
    }
    assert_near(sum / 400, 120.0, 6.0);
}

// Births beyond capacity are dropped and counted, never stored.
static void test_capacity(void **) {
    Scene s = test::quiet_scene();
    s.params[FLAME_PARAM_EMIT_RATE] = 100;
    s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 1;
    Simulation sim(s, 1, 10);
    sim.step(0.5);
    assert_int_equal(sim.particles().count, 10);
    assert_int_equal(sim.emitted(), 50);
    assert_int_equal(sim.dropped(), 40);
    // Particles that are born and die inside one substep are counted, not stored.
    s.params[FLAME_PARAM_EMIT_RATE] = 1e6;
    s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 1e-4;
    Simulation fast(s, 1, 1000);
    fast.step(0.1);
    assert_int_equal(fast.emitted(), 100000);
    assert_true(fast.particles().count >= 99 && fast.particles().count <= 101);
    assert_int_equal(fast.dropped(), 0);
}

static bool same_particles(const Simulation &a, const Simulation &b) {
    const ParticleStore &p = a.particles(), &q = b.particles();
    if (p.count != q.count) return false;
    const size_t n = p.count * sizeof(double);
    return std::memcmp(p.x.data(), q.x.data(), n) == 0 && std::memcmp(p.y.data(), q.y.data(), n) == 0 &&
           std::memcmp(p.z.data(), q.z.data(), n) == 0 &&
           std::memcmp(p.id.data(), q.id.data(), p.count * sizeof(uint64_t)) == 0;
}

// Same seed, same particles bit for bit; another seed differs; halving the
// substep changes no birth, no lifetime and no draw, only the integration.
static void test_determinism(void **) {
    Scene s = test::quiet_scene();
    Params &p = s.params;
    p[FLAME_PARAM_EMIT_RATE] = 192;
    p[FLAME_PARAM_EMIT_SIZE] = 0.1;
    p[FLAME_PARAM_EMIT_JITTER] = 1;
    p[FLAME_PARAM_PARTICLE_LIFETIME] = 10.0 / 24;
    p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = 0.5;
    p[FLAME_PARAM_BUOYANCY_K] = 2;
    p[FLAME_PARAM_INTERACTION_K] = 0.01;
    p[FLAME_PARAM_VORTEX_COUNT] = 8;
    s.vortex_region = {{-0.3, 0, -0.3}, {0.3, 1, 0.3}};
    Simulation a(s, 42, 1000), b(s, 42, 1000), c(s, 43, 1000);
    Scene fine = s;
    fine.params[FLAME_PARAM_SIM_MAX_SUBSTEP] = 1.0 / 48;
    Simulation d(fine, 42, 1000);
    for (int i = 0; i < 48; ++i) {
        a.step(1.0 / 24); b.step(1.0 / 24); c.step(1.0 / 24); d.step(1.0 / 24);
    }
    assert_true(same_particles(a, b));
    assert_false(same_particles(a, c));
    assert_int_equal(d.substeps(), 2 * a.substeps());
    const ParticleStore &pa = a.particles(), &pd = d.particles();
    assert_int_equal(pa.count, pd.count);
    for (uint32_t i = 0; i < pa.count; ++i) {
        assert_int_equal(pa.id[i], pd.id[i]);
        assert_true(pa.birth[i] == pd.birth[i] && pa.lifetime[i] == pd.lifetime[i]);
    }
    for (uint32_t j = 0; j < a.field().random_count(); ++j) {
        assert_int_equal(a.field().slots()[j].rebirth, d.field().slots()[j].rebirth);
        assert_true(a.field().slots()[j].current.centre.x == d.field().slots()[j].current.centre.x);
    }
}

// A reset is a fresh start: the same particles again.
static void test_reset(void **) {
    Scene s = test::quiet_scene();
    s.params[FLAME_PARAM_EMIT_RATE] = 100;
    s.params[FLAME_PARAM_BUOYANCY_K] = 1;
    s.params[FLAME_PARAM_VORTEX_COUNT] = 4;
    Simulation a(s, 9, 100), b(s, 9, 100);
    a.step(0.7);
    a.reset();
    assert_int_equal(a.particles().count, 0);
    assert_true(a.time() == 0.0);
    a.step(0.3);
    b.step(0.3);
    assert_true(same_particles(a, b));
}

// The columns' pairs go back to their storage's start at different steps
// (src/particles.hpp), a pair a step by choice and any that must: flames at
// their capacity whose particles live a few substeps, stepped one and ten
// substeps a step, with pairs moved a pair a step (as the default does from
// stagger_min particles on), all as soon as they can, only when they must,
// or as the default does at this size (all at once), have the same
// particles bit for bit, every pair's window with room for a capacity of
// births after each step.
static void test_front_pairs(void **) {
    Scene s = test::quiet_scene();
    Params &p = s.params;
    p[FLAME_PARAM_EMIT_RATE] = 20000;
    p[FLAME_PARAM_PARTICLE_LIFETIME] = 0.05;
    p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = 0.5;
    p[FLAME_PARAM_BUOYANCY_K] = 1;
    p[FLAME_PARAM_SIM_MAX_SUBSTEP] = 0.01;
    constexpr uint32_t cap = 900;  // below the ~1,000 alive: births dropped
    for (const double dt : {0.01, 0.1}) {
        static_assert(cap < ParticleStore::stagger_min, "the default moves the pairs together here");
        Simulation sim[4] = {Simulation(s, 3, cap), Simulation(s, 3, cap), Simulation(s, 3, cap),
                             Simulation(s, 3, cap)};
        const int mode[4] = {3, 1, 2, 0};
        for (int m = 0; m < 4; ++m) sim[m].force_front(mode[m]);
        uint32_t last[4][ParticleStore::pairs] = {};
        uint32_t single = 0, several = 0, apart = 0, forced = 0;
        for (int step = 0; step < 300; ++step) {
            uint32_t reset[4] = {0, 0, 0, 0};
            for (int m = 0; m < 4; ++m) {
                sim[m].step(dt);
                const ParticleStore &ps = sim[m].particles();
                for (int q = 0; q < ParticleStore::pairs; ++q) {
                    reset[m] += ps.base(q) < last[m][q];
                    last[m][q] = ps.base(q);
                    assert_true(uint64_t{ps.base(q)} + cap <= uint64_t{ParticleStore::room} * cap);
                }
            }
            // A step of one substep moves one pair at most by default.
            if (dt == 0.01) assert_true(reset[0] <= 1);
            single += reset[0] == 1;
            several += reset[0] >= 2;
            apart += sim[0].particles().base(0) != sim[0].particles().base(2);
            // The default, below stagger_min: the pairs together.
            const ParticleStore &together = sim[3].particles();
            assert_true(together.base(0) == together.base(1) && together.base(1) == together.base(2));
            forced += reset[2] > 0;
            for (int m = 1; m < 4; ++m) {
                assert_true(same_particles(sim[0], sim[m]));
                const ParticleStore &pa = sim[0].particles(), &pb = sim[m].particles();
                for (uint32_t i = 0; i < pa.count; ++i)
                    assert_true(pa.birth[i] == pb.birth[i] && pa.lifetime[i] == pb.lifetime[i]);
            }
        }
        assert_true(sim[0].dropped() > 0);
        assert_true(single > 0 && apart > 0 && forced > 0);
        // Ten substeps a step: some pairs must go beside the one by choice.
        if (dt == 0.1) assert_true(several > 0);
    }
}

// The default's choice by the store's size: from stagger_min particles on a
// pair a step (the first whose window has left its storage's start), below
// it every pair that can go. The window is moved by removals of the oldest
// alone and as many births (nothing is copied, so no particle need be
// written: the columns' storage stays untouched).
static void test_front_pairs_by_size(void **) {
    for (const uint32_t n : {ParticleStore::stagger_min - 1, ParticleStore::stagger_min}) {
        ParticleStore s;
        s.reserve(n + 100);
        s.count = n;
        // The oldest quarter dies and as many are born, until the windows
        // start past their length.
        for (uint32_t round = 0; s.base(0) < s.count; ++round) {
            assert_true(round < 8);
            Deaths d;
            d.first = 0;
            d.count = s.count / 4;
            d.last = d.count - 1;
            const ParticleStore::Removal r = s.plan(d);
            assert_true(r.up && r.moves == 0);
            s.removed(r);
            s.count += d.count;
        }
        assert_int_equal(s.count, n);
        bool another = true;
        const unsigned pairs = s.front_pairs(another);
        assert_false(another);
        assert_int_equal(pairs, n < ParticleStore::stagger_min ? 7u : 1u);
        // Once it has moved, the next step takes the next pair.
        s.moved_to_front(pairs);
        another = true;
        assert_int_equal(s.front_pairs(another), n < ParticleStore::stagger_min ? 0u : 2u);
    }
}

// The store's removal of the dead against a plain filter: the survivors in
// order, whatever the pattern of deaths (a block at the front, scattered at
// the front as with random lifetimes, at the end, everywhere), whichever
// side moves, however the census is split, with either kernel, all six
// columns at once or half of them at a time (ColumnHalf, as two workers
// split it), and after the window has moved back to the storage's start. Births append at the end as
// in a flame.
static void test_store_removal(void **) {
    constexpr uint32_t cap = 3000;
    ParticleStore s;
    s.reserve(cap);
    std::vector<uint64_t> ids;  // the reference: the live ids in order
    uint64_t next_id = 0, lcg = 12345;
    auto rnd = [&] {
        lcg = lcg * 6364136223846793005ull + 1442695040888963407ull;
        return static_cast<double>(lcg >> 11) * 0x1p-53;
    };
    uint32_t fronts = 0, staggered = 0, forced = 0, ups = 0, downs = 0, hooked_ups = 0, hooked_downs = 0,
             halved_ups = 0, halved_downs = 0;
    for (int round = 0; round < 400; ++round) {
        // Births: birth = their id, so a particle's data says who it is.
        const auto born = static_cast<uint32_t>(std::min<double>(cap - s.count, 200 * rnd()));
        for (uint32_t j = 0; j < born; ++j) {
            const uint32_t i = s.count + j;
            const double id = static_cast<double>(next_id);
            s.x[i] = id + 0.25; s.y[i] = id + 0.5; s.z[i] = id + 0.75;
            s.birth[i] = id;
            s.lifetime[i] = 1e13;
            s.id[i] = next_id;
            ids.push_back(next_id++);
        }
        s.count += born;
        // Deaths: chosen by setting lifetimes to 0 (dead at any t >= birth).
        const int pattern = round % 4;
        for (uint32_t i = 0; i < s.count; ++i) {
            const double f = static_cast<double>(i) / s.count;
            bool die = false;
            if (pattern == 0) die = f < 0.1;                           // the oldest, a block
            else if (pattern == 1) die = f < 0.4 && rnd() < 0.3;       // scattered among the oldest
            else if (pattern == 2) die = f > 0.7 && rnd() < 0.5;       // among the youngest
            else die = rnd() < 0.2;                                    // anywhere
            if (die) s.lifetime[i] = 0.0;
        }
        const double t = 1e12;
        std::vector<uint64_t> want;
        for (uint32_t i = 0; i < s.count; ++i)
            if (!s.dead(i, t)) want.push_back(s.id[i]);
        // The census in uneven pieces, merged in another order.
        std::vector<Deaths> parts;
        for (uint32_t b = 0; b < s.count;) {
            const uint32_t e = std::min<uint32_t>(s.count, b + 1 + static_cast<uint32_t>(700 * rnd()));
            parts.push_back(s.census(t, b, e));
            b = e;
        }
        Deaths d;
        for (size_t k = parts.size(); k-- > 0;) d.merge(parts[k]);
        const ParticleStore::Removal r = s.plan(d);
        s.portable_compaction = round % 16 >= 8;  // the portable kernels too, where AVX-512 would run
        ups += r.moves > 0 && r.up;
        downs += r.moves > 0 && !r.up;
        // Every other round with a pass over the pieces of the span just
        // before they move (the simulation's update): it covers [lo, hi)
        // once, each piece before the compaction reads it (a piece's x is
        // stepped by 1 there, and the survivors carry it), in pieces of
        // many sizes.
        std::vector<uint8_t> seen(s.count, 0);
        std::vector<uint64_t> in_span;
        if (round % 8 < 4 && round / 8 % 2 == 1) {
            // Half the columns at a time (as two workers move them), in
            // either order.
            halved_ups += r.moves > 0 && r.up;
            halved_downs += r.moves > 0 && !r.up;
            const bool positions_first = round / 16 % 2 == 1;
            s.compact(r, positions_first ? ColumnHalf::positions : ColumnHalf::rest);
            s.compact(r, positions_first ? ColumnHalf::rest : ColumnHalf::positions);
        } else if (round % 8 < 4) {
            s.compact(r);
        } else {
            hooked_ups += r.moves > 0 && r.up;
            hooked_downs += r.moves > 0 && !r.up;
            for (uint32_t i = r.lo; i < r.hi; ++i) in_span.push_back(s.id[i]);
            s.compact(r, [&](uint32_t b, uint32_t e) {
                assert_true(r.lo <= b && b < e && e <= r.hi);
                for (uint32_t i = b; i < e; ++i) {
                    assert_int_equal(seen[i], 0);
                    seen[i] = 1;
                    s.x[i] += 1.0;
                }
            }, 1 + round % 97);
            for (uint32_t i = 0; i < seen.size(); ++i) assert_int_equal(seen[i], i >= r.lo && i < r.hi);
        }
        s.removed(r);
        // Rounds are steps. Until round 200 a pair a round where it can go
        // (front_mode 3: this store is below stagger_min); from 200 to 299
        // none by choice (as if each step's choice had gone to an earlier
        // substep), so that they must; from 300 on as the default does
        // here (all the pairs together).
        s.front_mode = round < 200 ? 3 : 0;
        bool another = round < 200 || round >= 300;
        const unsigned pairs = s.front_pairs(another);
        forced += pairs != 0 && round >= 200 && round < 300;
        if (pairs != 0) {
            for (uint32_t b = 0; b < s.count; b += 100) s.move_to_front(pairs, b, std::min(s.count, b + 100));
            s.moved_to_front(pairs);
            ++fronts;
            // Some pairs moved while others stayed: the columns' windows
            // start at different places of their storage.
            staggered += s.base(0) != s.base(1) || s.base(1) != s.base(2);
        }
        // Room for the next births up to the capacity in every pair's storage.
        for (int p = 0; p < ParticleStore::pairs; ++p)
            assert_true(uint64_t{s.base(p)} + cap <= uint64_t{ParticleStore::room} * cap);
        assert_int_equal(s.count, want.size());
        for (uint32_t i = 0; i < s.count; ++i) {
            assert_int_equal(s.id[i], want[i]);
            const double id = static_cast<double>(want[i]);
            const bool stepped = std::binary_search(in_span.begin(), in_span.end(), want[i]);
            assert_true(s.birth[i] == id && s.x[i] == id + 0.25 + (stepped ? 1.0 : 0.0) &&
                        s.y[i] == id + 0.5 && s.z[i] == id + 0.75 && s.lifetime[i] == 1e13);
            s.x[i] = id + 0.25;
        }
        // Survivors live on.
        for (uint32_t i = 0; i < s.count; ++i) s.lifetime[i] = 1e13;
    }
    // Every way through was taken.
    assert_true(fronts > 0 && staggered > 0 && forced > 0 && ups > 0 && downs > 0 && hooked_ups > 0 && hooked_downs > 0 &&
                halved_ups > 0 && halved_downs > 0);
    // The serial whole.
    s.lifetime[0] = 0.0;
    const uint64_t second = s.id[1];
    const uint32_t n = s.count;
    s.remove_dead(1e12);
    assert_int_equal(s.count, n - 1);
    assert_int_equal(s.id[0], second);
}

// The census kernels agree: the same count, first and last dead and marks,
// for every offset and length up to a few groups of eight and for long runs,
// with deaths nowhere, everywhere, alone at either end and scattered, and
// NaN (the poison build's unwritten storage) counting as alive in both.
static void test_census_kernels(void **) {
    if (!census_avx2_available()) skip();
    constexpr uint32_t n = 600;
    std::vector<double> birth(n), lifetime(n);
    std::vector<uint8_t> a(n + 8), b(n + 8);
    uint64_t lcg = 99;
    auto rnd = [&] {
        lcg = lcg * 6364136223846793005ull + 1442695040888963407ull;
        return static_cast<double>(lcg >> 11) * 0x1p-53;
    };
    const double t = 10.0;
    uint32_t cases = 0;
    for (int pattern = 0; pattern < 6; ++pattern) {
        for (uint32_t i = 0; i < n; ++i) {
            birth[i] = 9.0;
            lifetime[i] = 2.0;  // alive at t
            bool die = false;
            if (pattern == 1) die = true;
            else if (pattern == 2) die = i == 0;
            else if (pattern == 3) die = i == n - 1;
            else if (pattern == 4) die = rnd() < 0.3;
            else if (pattern == 5) die = rnd() < 0.05;
            if (die) lifetime[i] = rnd() < 0.5 ? 1.0 : 0.5;  // t - birth = 1 >= 1: dead at exactly its age
            if (pattern == 5 && rnd() < 0.05) lifetime[i] = std::nan("");
        }
        for (uint32_t lo = 0; lo < 20; ++lo)
            for (uint32_t hi : {lo, lo + 1, lo + 7, lo + 8, lo + 9, lo + 17, lo + 31, n - 1, n}) {
                if (hi < lo || hi > n) continue;
                std::fill(a.begin(), a.end(), 7);
                std::fill(b.begin(), b.end(), 7);
                const Deaths x = census_portable(birth.data(), lifetime.data(), a.data(), t, lo, hi);
                const Deaths y = census_avx2(birth.data(), lifetime.data(), b.data(), t, lo, hi);
                assert_int_equal(x.count, y.count);
                if (x.count > 0) {
                    assert_int_equal(x.first, y.first);
                    assert_int_equal(x.last, y.last);
                }
                assert_memory_equal(a.data(), b.data(), a.size());  // nothing outside [lo, hi) written either
                ++cases;
            }
    }
    assert_true(cases > 500);
}

// The compaction kernels agree: over spans of every length around a few
// groups of eight and longer, with deaths nowhere but the span's dead end,
// everywhere, scattered thinly and thickly, in pieces of any size as the
// store calls them, both ways, the AVX-512 ones leave the same survivors in
// the same places as the portable ones (a particle a time), return the same
// next place, and touch nothing outside the span (the places above it up,
// below it down). NaN payloads and -0 move as bits.
static void test_compact_kernels(void **) {
    if (!compact_avx512_available()) skip();
    constexpr uint32_t pad = 16, n = 400;
    uint64_t lcg = 31;
    auto rnd = [&] {
        lcg = lcg * 6364136223846793005ull + 1442695040888963407ull;
        return lcg >> 11;
    };
    struct Columns {
        std::vector<double> v[5];
        std::vector<uint64_t> id;
        CompactColumns c() {
            return {v[0].data() + pad, v[1].data() + pad, v[2].data() + pad, v[3].data() + pad,
                    v[4].data() + pad, id.data() + pad};
        }
        bool operator==(const Columns &o) const {
            for (int k = 0; k < 5; ++k)
                if (std::memcmp(v[k].data(), o.v[k].data(), v[k].size() * sizeof(double))) return false;
            return id == o.id;
        }
    };
    uint32_t cases = 0;
    std::vector<uint8_t> alive(n + 2 * pad);
    for (int pattern = 0; pattern < 5; ++pattern)
        for (uint32_t len : {1u, 2u, 7u, 8u, 9u, 15u, 16u, 17u, 31u, 64u, 65u, 199u, 400u})
            for (int up = 0; up < 2; ++up) {
                Columns a;
                for (auto &v : a.v) v.resize(n + 2 * pad);
                a.id.resize(n + 2 * pad);
                for (uint32_t i = 0; i < n + 2 * pad; ++i) {
                    for (int k = 0; k < 5; ++k) {
                        const uint64_t bits = rnd() % 16 == 0 ? 0x7ff8000000000000ull | i | uint64_t(k) << 40
                                              : rnd() % 16 == 0 ? 0x8000000000000000ull  // -0
                                                                 : (rnd() & 0x3fffffffffffffull) | 0x3ff0000000000000ull;
                        std::memcpy(&a.v[k][i], &bits, 8);
                    }
                    a.id[i] = rnd();
                }
                for (uint32_t i = 0; i < len; ++i) {
                    bool dies = false;
                    if (pattern == 1) dies = true;
                    else if (pattern == 2) dies = rnd() % 10 < 3;
                    else if (pattern == 3) dies = rnd() % 20 == 0;
                    else if (pattern == 4) dies = rnd() % 10 < 8;
                    alive[pad + i] = dies ? 0 : 1;
                }
                // The span as the store gives it: up, [first, last] with the
                // last dead, from w = last down; down, with the first dead,
                // from first + 1 on with w = first.
                if (up) alive[pad + len - 1] = 0;
                else alive[pad] = 0;
                Columns b = a;
                const uint32_t piece = 1 + static_cast<uint32_t>(rnd() % 70);
                const uint8_t *al = alive.data() + pad;
                uint32_t wa, wb;
                if (up) {
                    wa = wb = len - 1;
                    for (uint32_t hi = len; hi > 0;) {
                        const uint32_t lo = hi > piece ? hi - piece : 0;
                        wa = compact_up_portable(a.c(), al, lo, hi, wa);
                        wb = compact_up_avx512(b.c(), al, lo, hi, wb);
                        hi = lo;
                    }
                } else {
                    wa = wb = 0;
                    for (uint32_t lo = 1; lo < len;) {
                        const uint32_t hi = std::min(len, lo + piece);
                        wa = compact_down_portable(a.c(), al, lo, hi, wa);
                        wb = compact_down_avx512(b.c(), al, lo, hi, wb);
                        lo = hi;
                    }
                }
                assert_int_equal(wa, wb);
                // The survivors' places: (w, len) up, [0, w) down; the
                // places outside the span as they were.
                const uint32_t s0 = up ? wa + 1 : 0, s1 = up ? len : wa;
                for (int k = 0; k < 6; ++k) {
                    const void *pa = k < 5 ? static_cast<const void *>(a.v[k].data()) : a.id.data();
                    const void *pb = k < 5 ? static_cast<const void *>(b.v[k].data()) : b.id.data();
                    const auto *x = static_cast<const unsigned char *>(pa), *y = static_cast<const unsigned char *>(pb);
                    assert_memory_equal(x + 8 * (pad + s0), y + 8 * (pad + s0), 8 * size_t{s1 - s0});
                    assert_memory_equal(x, y, 8 * size_t{pad});
                    assert_memory_equal(x + 8 * (pad + len), y + 8 * (pad + len), 8 * size_t{n + pad - len});
                }
                ++cases;
            }
    assert_int_equal(cases, 5 * 13 * 2);
}

// Births a block at a time (Emitter::births: eight at a time in AVX-512 on a
// grid where the CPU has it) are bit for bit what birth() and birth_time()
// give one at a time: grids of 1 to 1024 points, any jitter, a block that
// wraps past the grid's last cell, blocks of every length around a multiple
// of eight, seeds with high bits set, an emitter whose rate changed (its
// epoch is not particle 0), a centre at -0 (y = -0 + 0 = +0 both ways), and
// the other shapes (one at a time); nothing written past the block.
static void test_block_births(void **) {
    uint32_t cases = 0;
    const double grids[] = {1, 2, 7, 200, 1024};
    const EmitterShape shapes[] = {EmitterShape::grid, EmitterShape::disk, EmitterShape::box};
    for (EmitterShape shape : shapes)
        for (double grid : grids)
            for (int variant = 0; variant < 3; ++variant) {
                Scene sc = test::quiet_scene();
                Params &p = sc.params;
                p[FLAME_PARAM_EMIT_GRID] = grid;
                p[FLAME_PARAM_EMIT_SIZE] = 0.37 + variant;
                p[FLAME_PARAM_EMIT_JITTER] = variant * 0.5;
                p[FLAME_PARAM_PARTICLE_LIFETIME] = 0.41 + variant;
                p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = variant * 0.45;
                sc.emitters[0].shape = shape;
                sc.emitters[0].centre = {0.25 * variant - 0.3, variant == 1 ? -0.0 : 0.125, -1.5};
                const EmitterSpec spec = Emitter::spec(sc, 0);
                const uint64_t seed = variant == 2 ? 0xfedcba9876543210ull : 7u + variant;
                Emitter em;
                em.reset(0.0, 1000.0 + variant);
                if (variant > 0) {  // a new rate from particle 12345 on
                    em.consume(12345);
                    em.set_rate(3.5, 777.0);
                }
                const uint64_t nn = static_cast<uint64_t>(grid) * static_cast<uint64_t>(grid);
                const uint64_t starts[] = {em.next(), em.next() + 4 * nn - 3, em.next() + 5 * nn + 1};
                for (uint64_t k0 : starts)
                    for (uint32_t n : {1u, 7u, 8u, 9u, 16u, 23u, 64u, 101u}) {
                        // Eight places past the births, which nothing may write.
                        constexpr double guard = -12345.0;
                        std::vector<double> x(n + 8, guard), y(n + 8, guard), z(n + 8, guard),
                            birth(n + 8, guard), life(n + 8, guard);
                        std::vector<uint64_t> id(n + 8, 777);
                        const uint32_t e = variant;  // the emitter's number only makes the ids
                        em.births(sc, spec, seed, e, k0, n,
                                  {x.data(), y.data(), z.data(), birth.data(), life.data(), id.data()});
                        for (uint32_t j = n; j < n + 8; ++j)
                            assert_true(x[j] == guard && y[j] == guard && z[j] == guard && birth[j] == guard &&
                                        life[j] == guard && id[j] == 777);
                        for (uint32_t j = 0; j < n; ++j) {
                            const uint64_t k = k0 + j, want_id = Emitter::particle_id(e, k);
                            const Emitter::Birth b = Emitter::birth(sc, spec, seed, want_id, k);
                            const double want_t = em.birth_time(k);
                            assert_int_equal(id[j], want_id);
                            assert_memory_equal(&x[j], &b.position.x, sizeof(double));
                            assert_memory_equal(&y[j], &b.position.y, sizeof(double));
                            assert_memory_equal(&z[j], &b.position.z, sizeof(double));
                            assert_memory_equal(&life[j], &b.lifetime, sizeof(double));
                            assert_memory_equal(&birth[j], &want_t, sizeof(double));
                        }
                        ++cases;
                    }
            }
    assert_int_equal(cases, 3 * 5 * 3 * 3 * 8);
    print_message("block births: %s path\n", Emitter::vector_births() ? "AVX-512" : "portable");
}

// The library's exp is within 2 ulp of the C library's (correctly rounded or
// nearly) over the temperature's range [-1, 0], densely, and over [-708, 709]
// sampled; exact at 0; the C library's outside and for NaN.
static void test_model_exp(void **) {
    auto ulps = [](double a, double b) {
        int64_t ia, ib;
        std::memcpy(&ia, &a, 8);
        std::memcpy(&ib, &b, 8);
        return ia > ib ? ia - ib : ib - ia;
    };
    int64_t worst = 0;
    for (int i = 0; i <= 1000000; ++i) {
        const double x = -static_cast<double>(i) / 1000000.0;
        worst = std::max(worst, ulps(model_exp(x), std::exp(x)));
    }
    for (int i = 0; i <= 200000; ++i) {
        const double x = -708.0 + 1417.0 * static_cast<double>(i) / 200000.0;
        worst = std::max(worst, ulps(model_exp(x), std::exp(x)));
    }
    print_message("model_exp: at most %lld ulp from exp\n", static_cast<long long>(worst));
    assert_true(worst <= 2);
    assert_true(model_exp(0.0) == 1.0);
    assert_true(model_exp(-800.0) == std::exp(-800.0) && model_exp(800.0) == std::exp(800.0));
    assert_true(std::isnan(model_exp(std::nan(""))));
}

// The buoyancy of those sharing one time, and of newborns each at its own,
// eight at a time in AVX-512 where the CPU has it, is bit for bit the
// one-at-a-time formula: both curves,
// every offset and length about a multiple of eight, ages past the lifetime
// (u clamped to 1), negative and huge ages (a block outside exp's range
// takes the scalar loop), NaN.
static void test_vector_buoyancy(void **) {
    constexpr uint32_t n = 300;
    std::vector<double> birth(n), life(n), vy(n), want(n);
    uint64_t lcg = 5;
    auto rnd = [&] {
        lcg = lcg * 6364136223846793005ull + 1442695040888963407ull;
        return static_cast<double>(lcg >> 11) * 0x1p-53;
    };
    uint32_t cases = 0;
    for (int curve : {0, 1})
        for (int pattern = 0; pattern < 3; ++pattern) {
            for (uint32_t i = 0; i < n; ++i) {
                birth[i] = 10.0 - 2.0 * rnd();
                life[i] = 0.2 + rnd();
                if (pattern == 1 && i % 37 == 5) birth[i] = 1e6;    // age -10^6: exp's range left
                if (pattern == 2 && i % 41 == 3) life[i] = std::nan("");
            }
            const double t = 10.5, e_max = 1.7, k_a = 0.3;
            for (uint32_t lo = 0; lo < 17; ++lo)
                for (uint32_t len : {0u, 1u, 7u, 8u, 9u, 16u, 63u, 200u}) {
                    const uint32_t hi = std::min(n, lo + len);
                    for (uint32_t i = 0; i < n; ++i) vy[i] = want[i] = 0.25 * i;
                    add_buoyancy(curve, e_max, k_a, t, birth.data(), life.data(), vy.data(), lo, hi);
                    for (uint32_t i = lo; i < hi; ++i)
                        want[i] += buoyancy_velocity(k_a, temperature(curve, e_max, t - birth[i], life[i]));
                    assert_memory_equal(vy.data(), want.data(), n * sizeof(double));
                    // Newborns, each at its stage time (the Stage's own
                    // newborn_time, which the vector loop repeats).
                    Stage st{};
                    st.c = 0.5 * (len % 3);
                    st.t1 = 10.25;
                    add_newborn_buoyancy(curve, e_max, k_a, st.c, st.t1, birth.data(), life.data(), vy.data(), lo, hi);
                    for (uint32_t i = lo; i < hi; ++i) {
                        const double ti = st.newborn_time(birth[i]);
                        want[i] += buoyancy_velocity(k_a, temperature(curve, e_max, ti - birth[i], life[i]));
                    }
                    assert_memory_equal(vy.data(), want.data(), n * sizeof(double));
                    ++cases;
                }
        }
    assert_int_equal(cases, 2 * 3 * 17 * 8);
    print_message("buoyancy: %s path\n", vector_buoyancy() ? "AVX-512" : "portable");
}

// A copied simulation is its own: stepping the copy leaves the original as
// it was, and the copy goes on as the original would (the store's columns
// point into its own storage, not the original's).
static void test_copy_is_independent(void **) {
    Scene s = test::quiet_scene();
    s.params[FLAME_PARAM_EMIT_RATE] = 200;
    s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 0.3;
    s.params[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = 0.5;
    s.params[FLAME_PARAM_BUOYANCY_K] = 1;
    Simulation a(s, 4, 500);
    for (int i = 0; i < 30; ++i) a.step(1.0 / 24);  // the window has moved and come back
    const uint64_t before = a.state_hash();
    Simulation b = a;
    Simulation c(s, 4, 500);
    c = a;
    for (int i = 0; i < 30; ++i) b.step(1.0 / 24);
    assert_true(a.state_hash() == before);
    for (int i = 0; i < 30; ++i) a.step(1.0 / 24);
    assert_true(a.state_hash() == b.state_hash());
    assert_true(same_particles(a, b));
    for (int i = 0; i < 30; ++i) c.step(1.0 / 24);
    assert_true(same_particles(a, c));
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_emission_count),
        cmocka_unit_test(test_grid_positions),
        cmocka_unit_test(test_buoyancy_closed_form),
        cmocka_unit_test(test_temperature_curves),
        cmocka_unit_test(test_death_at_exact_age),
        cmocka_unit_test(test_steady_count),
        cmocka_unit_test(test_capacity),
        cmocka_unit_test(test_determinism),
        cmocka_unit_test(test_reset),
        cmocka_unit_test(test_store_removal),
        cmocka_unit_test(test_front_pairs),
        cmocka_unit_test(test_front_pairs_by_size),
        cmocka_unit_test(test_copy_is_independent),
        cmocka_unit_test(test_census_kernels),
        cmocka_unit_test(test_compact_kernels),
        cmocka_unit_test(test_block_births),
        cmocka_unit_test(test_model_exp),
        cmocka_unit_test(test_vector_buoyancy),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
