// Simulate only the effects a scene calls for (issue 5): the step is built
// from the enabled effects, a disabled one does no work, and disabling equals
// zero strength bit for bit; the vortex grid equals the brute-force sum bit
// for bit; emitters of every shape; the flame's transform.
#include <cmath>
#include <cstring>
#include <vector>
extern "C" {
#include "check.h"
}
#include "flame3d.h"
#include "presets.hpp"
#include "scenes.hpp"
#include "camera.hpp"
#include "render.hpp"
#include "simulation.hpp"
#include "tasks.hpp"

using namespace flame3d;

// Every effect on, with non-zero strengths, in a candle-like scene.
static Scene all_effects_scene() {
    Scene s = *preset_find("candle");
    Params &p = s.params;
    p[FLAME_PARAM_WIND_X] = 0.3;
    p[FLAME_PARAM_WIND_Z] = -0.1;
    p[FLAME_PARAM_VORTEX_DRIFT] = 0.4;
    s.effects = FLAME_EFFECT_ALL;
    return s;
}

static bool same_positions(const Simulation &a, const Simulation &b) {
    const ParticleStore &p = a.particles(), &q = b.particles();
    if (p.count != q.count || p.count == 0) return false;
    const size_t n = p.count * sizeof(double);
    return std::memcmp(p.x.data(), q.x.data(), n) == 0 && std::memcmp(p.y.data(), q.y.data(), n) == 0 &&
           std::memcmp(p.z.data(), q.z.data(), n) == 0;
}

static void run(Simulation &s) {
    for (int i = 0; i < 36; ++i) s.step(1.0 / 24);
}

struct EffectCase {
    uint32_t bit;
    void (*zero)(Scene &);            // the effect's strength set to 0
    uint64_t Counters::*counter;      // the work it does
};

static const EffectCase cases[] = {
    {FLAME_EFFECT_RANDOM_VORTICES,
     [](Scene &s) { s.params[FLAME_PARAM_VORTEX_SPEED_MIN] = s.params[FLAME_PARAM_VORTEX_SPEED_MAX] = 0; },
     nullptr},
    {FLAME_EFFECT_FIXED_VORTICES, [](Scene &s) { s.params[FLAME_PARAM_FIXED_SPEED_SCALE] = 0; }, nullptr},
    {FLAME_EFFECT_INTERACTION, [](Scene &s) { s.params[FLAME_PARAM_INTERACTION_K] = 0; }, &Counters::pairs},
    {FLAME_EFFECT_BUOYANCY, [](Scene &s) { s.params[FLAME_PARAM_BUOYANCY_K] = 0; }, &Counters::buoyancy},
    {FLAME_EFFECT_WIND,
     [](Scene &s) { s.params[FLAME_PARAM_WIND_X] = s.params[FLAME_PARAM_WIND_Z] = 0; }, &Counters::wind},
    {FLAME_EFFECT_VORTEX_DRIFT, [](Scene &s) { s.params[FLAME_PARAM_VORTEX_DRIFT] = 0; }, &Counters::drift},
};

// Disabling an effect gives the same particles, bit for bit, as setting its
// strength to 0, and the disabled effect's counter stays 0.
static void test_disabled_equals_zero_strength(void **) {
    for (const EffectCase &c : cases) {
        Scene off = all_effects_scene();
        off.effects &= ~c.bit;
        Scene zero = all_effects_scene();
        c.zero(zero);
        Simulation a(off, 3, 4096), b(zero, 3, 4096);
        run(a);
        run(b);
        if (!same_positions(a, b)) {
            print_error("effect 0x%x: disabled and zero strength differ\n", c.bit);
            fail();
        }
        if (c.counter) {
            assert_int_equal(a.counters().*c.counter, 0);
            assert_true(b.counters().*c.counter > 0);
        }
        // And turning it off changes the flame when the strength is not 0.
        Simulation on(all_effects_scene(), 3, 4096);
        run(on);
        assert_false(same_positions(a, on));
    }
}

// No effects: no work at all but the emission and the motion of nothing.
static void test_nothing_enabled(void **) {
    Scene s = all_effects_scene();
    s.effects = 0;
    s.params[FLAME_PARAM_TEMPERATURE_CURVE] = 0;
    Simulation sim(s, 1, 4096);
    run(sim);
    const Counters &c = sim.counters();
    assert_true(c.vortex == 0 && c.pairs == 0 && c.buoyancy == 0 && c.wind == 0 && c.drift == 0);
    assert_true(c.force > 0);
    // Every particle is still where it was born.
    const ParticleStore &p = sim.particles();
    for (uint32_t i = 0; i < p.count; ++i) assert_true(p.y[i] == 0.0);
}

// The fade effect and temperature.curve are one setting.
static void test_fade_is_the_curve(void **) {
    flame_t *f = nullptr;
    assert_ok(flame_create(nullptr, &f));
    uint32_t m = 0;
    assert_ok(flame_get_effects(f, &m));
    assert_true(m & FLAME_EFFECT_TEMPERATURE_FADE);  // the candle fades
    assert_ok(flame_set_param(f, FLAME_PARAM_TEMPERATURE_CURVE, 0));
    assert_ok(flame_get_effects(f, &m));
    assert_false(m & FLAME_EFFECT_TEMPERATURE_FADE);
    assert_ok(flame_set_effects(f, m | FLAME_EFFECT_TEMPERATURE_FADE));
    double v = 0;
    assert_ok(flame_get_param(f, FLAME_PARAM_TEMPERATURE_CURVE, &v));
    assert_true(v == 1.0);
    // Bits outside FLAME_EFFECT_ALL are refused, the flame unchanged.
    uint64_t h0 = 0, h1 = 1;
    assert_ok(flame_state_hash(f, &h0));
    assert_int_equal(flame_set_effects(f, 0x80), FLAME_ERR_INVALID_ARGUMENT);
    assert_non_null(std::strstr(flame_last_error(f), "mask"));
    assert_int_equal(flame_set_effects(nullptr, 0), FLAME_ERR_INVALID_ARGUMENT);
    assert_int_equal(flame_get_effects(f, nullptr), FLAME_ERR_INVALID_ARGUMENT);
    assert_ok(flame_state_hash(f, &h1));
    assert_true(h0 == h1);
    // The counters say which effects did work.
    assert_ok(flame_set_effects(f, FLAME_EFFECT_BUOYANCY));
    for (int i = 0; i < 24; ++i) assert_ok(flame_step(f, 1.0 / 24));
    flame_stats st;
    st.struct_size = sizeof st;
    assert_ok(flame_get_stats(f, &st));
    assert_int_equal(st.effects, FLAME_EFFECT_BUOYANCY);
    assert_true(st.buoyancy_evaluations > 0 && st.force_evaluations == st.buoyancy_evaluations);
    assert_true(st.vortex_evaluations == 0 && st.pair_interactions == 0 && st.wind_evaluations == 0);
    flame_destroy(f);
}

// 1,000 vortices: the grid visits only the vortices near each particle and
// gives the brute-force velocities bit for bit.
static void test_vortex_grid_exact(void **) {
    Scene s = all_effects_scene();
    s.params[FLAME_PARAM_VORTEX_COUNT] = 1000;
    s.params[FLAME_PARAM_VORTEX_RADIUS_MIN] = 0.02;
    s.params[FLAME_PARAM_VORTEX_RADIUS_MAX] = 0.08;
    s.params[FLAME_PARAM_VORTEX_SPEED_MAX] = 2.0;
    s.params[FLAME_PARAM_EMIT_SIZE] = 0.6;
    s.vortex_region = {{-0.5, 0, -0.5}, {0.5, 1.5, 0.5}};
    Simulation grid(s, 5, 4096), brute(s, 5, 4096);
    grid.force_vortex_grid(1);
    brute.force_vortex_grid(0);
    run(grid);
    run(brute);
    assert_true(same_positions(grid, brute));
    const double ratio = static_cast<double>(brute.counters().vortex) / static_cast<double>(grid.counters().vortex);
    print_message("vortex evaluations: brute %llu, grid %llu (%.1fx fewer)\n",
                  static_cast<unsigned long long>(brute.counters().vortex),
                  static_cast<unsigned long long>(grid.counters().vortex), ratio);
    assert_true(ratio > 20.0);
}

// Where every term acts on each particle alone, a substep takes each range
// of particles through all its stages and its update in one pass
// (Simulation::pointwise_substep): the same particles and the same counted
// work, bit for bit, as evaluating stage by stage over all of them, for every
// integrator and set of pointwise effects, with the grid and without, deaths
// scattered among the oldest (jittered lifetimes), steps of one and of
// several substeps, on one worker and on two, the removal's moves split
// between two workers by columns or not.
static void test_one_pass_equals_staged(void **) {
    const uint32_t vortices = FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_FIXED_VORTICES | FLAME_EFFECT_VORTEX_DRIFT;
    const uint32_t sets[] = {0, FLAME_EFFECT_BUOYANCY, FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_WIND, vortices,
                             FLAME_EFFECT_ALL & ~uint32_t{FLAME_EFFECT_INTERACTION}};
    TaskSystem two;
    two.use_pool(2);
    int compared = 0;
    for (int integrator = 0; integrator < 3; ++integrator)
        for (uint32_t effects : sets)
            for (int grid = 0; grid < 2; ++grid)
                for (uint32_t threads = 1; threads <= 2; ++threads)
                    for (int split = 0; split < 2; ++split) {
                    Scene s = all_effects_scene();
                    s.effects = effects;
                    s.params[FLAME_PARAM_SIM_INTEGRATOR] = integrator;
                    s.params[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = 0.5;
                    s.params[FLAME_PARAM_EMIT_RATE] = 6000;
                    s.params[FLAME_PARAM_EMIT_SIZE] = 0.3;
                    Simulation one_pass(s, 9, 8192), staged(s, 9, 8192);
                    staged.force_staged(true);
                    one_pass.force_split(split);
                    for (Simulation *sim : {&one_pass, &staged}) {
                        sim->force_vortex_grid(grid);
                        if (threads == 2) {
                            sim->reserve_workers(2);
                            sim->set_tasks(two);
                        }
                        for (int i = 0; i < 24; ++i) sim->step(i % 3 == 2 ? 0.1 : 1.0 / 24);
                    }
                    assert_true(one_pass.particles().count > 1000);
                    assert_true(same_positions(one_pass, staged));
                    assert_true(one_pass.state_hash() == staged.state_hash());
                    assert_memory_equal(&one_pass.counters(), &staged.counters(), sizeof(Counters));
                    ++compared;
                }
    print_message("%d flames: one pass = stage by stage\n", compared);
    assert_int_equal(compared, 120);
}

// A velocity component no enabled term writes is neither cleared nor
// integrated, and its coordinate is not advanced (Simulation::written_): x
// stays x bit for bit, a -0.0 too (x + 0 h would make it +0.0), and no
// velocity left by an earlier step's effects moves it; the components that
// are written do move. After steps with every pointwise effect (velocities
// in every component), each set of light effects for each integrator, on
// one worker and two: births and deaths alone write none, the buoyancy the
// vertical one, the wind all three.
static void test_unwritten_components(void **) {
    struct Set {
        uint32_t effects;
        unsigned written;  // bit 0 x, 1 y, 2 z
    };
    const Set sets[] = {{0, 0u},
                        {FLAME_EFFECT_BUOYANCY, 2u},
                        {FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE, 2u},
                        {FLAME_EFFECT_WIND, 7u}};
    TaskSystem two;
    two.use_pool(2);
    int checked = 0;
    for (int integrator = 0; integrator < 3; ++integrator)
        for (const Set &set : sets)
            for (uint32_t threads = 1; threads <= 2; ++threads) {
                Scene s = all_effects_scene();
                s.effects &= ~uint32_t{FLAME_EFFECT_INTERACTION};
                s.params[FLAME_PARAM_SIM_INTEGRATOR] = integrator;
                s.params[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = 0.5;
                s.params[FLAME_PARAM_EMIT_RATE] = 6000;
                Simulation sim(s, 5, 8192);
                if (threads == 2) {
                    sim.reserve_workers(2);
                    sim.set_tasks(two);
                }
                for (int i = 0; i < 12; ++i) sim.step(1.0 / 24);
                sim.set_effects(set.effects);
                // The simulation is not const: writing its store through
                // the const view is defined (a test's way in).
                auto &p = const_cast<ParticleStore &>(sim.particles());
                double *c[3] = {p.x.data(), p.y.data(), p.z.data()};
                for (uint32_t i = 0; i < p.count; i += 5)
                    for (double *v : c) v[i] = -0.0;
                std::vector<uint64_t> ids(p.id.data(), p.id.data() + p.count);
                std::vector<double> before[3];
                for (int k = 0; k < 3; ++k) before[k].assign(c[k], c[k] + p.count);
                sim.step(1.0 / 24);
                // The window may have moved: the columns seen again.
                c[0] = p.x.data(); c[1] = p.y.data(); c[2] = p.z.data();
                // Oldest first, so the particles alive before and after
                // meet in order of identity.
                uint32_t kept = 0, moved[3] = {0, 0, 0};
                for (uint32_t i = 0, j = 0; i < sim.particles().count && j < ids.size();) {
                    if (p.id[i] != ids[j]) {
                        if (p.id[i] > ids[j]) ++j;  // died
                        else ++i;                   // born in the step
                        continue;
                    }
                    for (int k = 0; k < 3; ++k) {
                        const bool same = std::memcmp(&c[k][i], &before[k][j], sizeof(double)) == 0;
                        if (!(set.written >> k & 1u) && !same) {
                            print_error("integrator %d effects 0x%x threads %u: coordinate %d of particle %llu "
                                        "moved (%a -> %a)\n", integrator, set.effects, threads, k,
                                        static_cast<unsigned long long>(ids[j]), before[k][j], c[k][i]);
                            fail();
                        }
                        moved[k] += !same;
                    }
                    ++kept;
                    ++i;
                    ++j;
                }
                assert_true(kept > 500);
                // The written ones move (the wind has no vertical part here).
                if (set.written & 1u) assert_true(moved[0] == kept);
                if (set.written & 2u && set.effects & FLAME_EFFECT_BUOYANCY) assert_true(moved[1] > kept / 2);
                if (set.written & 4u) assert_true(moved[2] == kept);
                ++checked;
            }
    assert_int_equal(checked, 24);
}

// A light pass on two workers splits its particles with each newborn counted
// as k particles (k measured by default): whatever k, every particle is
// taken once, so the states are those of one worker bit for bit. Light
// effect sets, lifetimes jittered or not, 24 steps of about 20,000
// particles, 2,000 of them newborn a step, so that the pass is cut into
// several ranges and the newborns' end of it falls into one or more; k from
// 1 (no weight) to more than the newborns can fill.
static void test_weighted_split(void **) {
    const uint32_t sets[] = {0, FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE,
                             FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_WIND};
    const double weights[] = {0.0, 1.0, 2.0, 3.0, 7.0, 64.0};
    TaskSystem two;
    two.use_pool(2);
    int compared = 0;
    for (uint32_t effects : sets)
        for (double jitter : {0.0, 0.5}) {
            Scene s = all_effects_scene();
            s.effects = effects;
            s.params[FLAME_PARAM_SIM_INTEGRATOR] = 1;
            s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 10.0 / 24;
            s.params[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = jitter;
            s.params[FLAME_PARAM_EMIT_RATE] = 48000;
            s.params[FLAME_PARAM_EMIT_SIZE] = 0.3;
            Simulation one(s, 5, 32768);
            for (int i = 0; i < 24; ++i) one.step(1.0 / 24);
            assert_true(one.particles().count > 15000);
            for (double k : weights) {
                Simulation split(s, 5, 32768);
                split.reserve_workers(2);
                split.set_tasks(two);
                split.pin_newborn_weight(k);
                for (int i = 0; i < 24; ++i) split.step(1.0 / 24);
                assert_true(same_positions(one, split));
                assert_true(one.state_hash() == split.state_hash());
                assert_memory_equal(&one.counters(), &split.counters(), sizeof(Counters));
                ++compared;
            }
        }
    print_message("%d flames split with newborns weighted = one worker\n", compared);
}

// The newborns' weight from the ranges' costs: a particle's cost from the
// ranges of old particles alone, a newborn's from the others less their old
// particles' share, smoothed a quarter a pass towards it, within 1 to
// max_weight, and kept where a pass had no range of either kind.
static void test_newborn_weight(void **) {
    using RC = Simulation::RangeCosts;
    RC c[2];
    c[0].add(0, 5000, 9000, 5000);      // old alone: 1 tick a particle
    c[1].add(5000, 9000, 9000, 4000);   // old alone
    c[1].add(9000, 10000, 9000, 6000);  // newborns alone: 6 ticks each
    assert_true(std::fabs(Simulation::next_newborn_weight(c, 2, 1.0) - (0.75 + 0.25 * 6.0)) < 1e-12);
    double w = 1.0;
    for (int i = 0; i < 60; ++i) w = Simulation::next_newborn_weight(c, 2, w);
    assert_true(std::fabs(w - 6.0) < 1e-6);
    // A range with old particles and newborns: their old ones' share is taken off.
    RC m[1];
    m[0].add(0, 8000, 9000, 8000);
    m[0].add(8000, 10000, 9000, 1000 + 5000);  // 1,000 old (1 tick each), 1,000 newborns (5 each)
    assert_true(std::fabs(Simulation::next_newborn_weight(m, 1, 2.0) - (1.5 + 0.25 * 5.0)) < 1e-12);
    // Only the first worker's costs count when one worker is named.
    assert_true(Simulation::next_newborn_weight(c, 1, 3.0) == 3.0);  // no newborn in it: kept
    // Clamped: a newborn 10^4 times a particle counts as max_weight, one
    // cheaper as 1.
    const double top = Simulation::max_weight;
    RC big[1], cheap[1];
    big[0].add(0, 100, 200, 100);
    big[0].add(100, 200, 100, 1000000);
    cheap[0].add(0, 100, 200, 100);
    cheap[0].add(100, 200, 100, 10);
    assert_true(Simulation::next_newborn_weight(big, 1, top) == top);
    assert_true(std::fabs(Simulation::next_newborn_weight(big, 1, 4.0) - (3.0 + 0.25 * top)) < 1e-12);
    assert_true(std::fabs(Simulation::next_newborn_weight(cheap, 1, 4.0) - (3.0 + 0.25)) < 1e-12);
    // A pass of one mixed range (no old particles alone), or no costs: kept.
    RC one_range[1];
    one_range[0].add(0, 1000, 900, 5000);
    assert_true(Simulation::next_newborn_weight(one_range, 1, 2.5) == 2.5);
    RC none[2];
    assert_true(Simulation::next_newborn_weight(none, 2, 7.0) == 7.0);
}

// The census looks only at the prefix of the store that can hold the dead
// at the substep's end (Simulation::mortal_prefix): a full census beside it
// (check_census_bound) finds no dead past it, and the states are those of a
// census over every particle, bit for bit. Lifetimes jittered by 0 to 1;
// three emitters, whose births interleave in time within a substep (the
// store is in birth order only substep by substep); steps of varied length
// (several substeps, or a tenth of one); the lifetime shortened and
// lengthened and the jitter changed on the way, so that particles of older
// settings live beside newer ones; at the end lifetimes shorter than a
// substep (a newborn can die: the census over every particle). And the bound
// bounds: most particles' census spared where lifetimes are not jittered.
static void test_census_bound(void **) {
    TaskSystem two;
    two.use_pool(2);
    int flames = 0;
    for (double jitter : {0.0, 0.5, 1.0})
        for (int emitters : {1, 3})
            for (uint32_t threads = 1; threads <= 2; ++threads) {
                Scene s = all_effects_scene();
                s.effects = FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE;
                s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 0.3;
                s.params[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = jitter;
                s.params[FLAME_PARAM_EMIT_RATE] = 6000;
                s.params[FLAME_PARAM_EMIT_SIZE] = 0.3;
                for (int e = 1; e < emitters; ++e) {
                    EmitterSpec spec;
                    spec.shape = e == 1 ? EmitterShape::disk : EmitterShape::box;
                    spec.centre = {0.2 * e, 0, 0};
                    spec.size = 0.2;
                    spec.rate = e == 1 ? 2500 : 900;
                    s.emitters.push_back(spec);
                }
                Simulation bounded(s, 3, 16384), full(s, 3, 16384);
                bounded.check_census_bound(true);
                full.force_census_bound(false);
                uint64_t substep_particles = 0;
                for (Simulation *sim : {&bounded, &full})
                    if (threads == 2) {
                        sim->reserve_workers(2);
                        sim->set_tasks(two);
                    }
                const double dts[] = {1.0 / 24, 0.1, 1.0 / 240, 0.013, 1.0 / 24};
                for (int i = 0; i < 70; ++i) {
                    const uint64_t substeps_before = bounded.substeps();
                    for (Simulation *sim : {&bounded, &full}) {
                        if (i == 20) sim->set_param(FLAME_PARAM_PARTICLE_LIFETIME, 0.12);
                        if (i == 30) sim->set_param(FLAME_PARAM_PARTICLE_LIFETIME_JITTER, 1.0 - jitter);
                        if (i == 40) sim->set_param(FLAME_PARAM_PARTICLE_LIFETIME, 0.5);
                        if (i == 60) sim->set_param(FLAME_PARAM_PARTICLE_LIFETIME, 0.01);
                        sim->step(dts[i % 5]);
                    }
                    // (each substep of the step counted with the step's end count)
                    if (i < 60) substep_particles += bounded.particles().count * (bounded.substeps() - substeps_before);
                    assert_true(bounded.state_hash() == full.state_hash());
                    if (i == 59) {
                        assert_true(bounded.particles().count > 1000);
                        // Most of the store spared, where no lifetime is jittered.
                        if (jitter == 0.0 && emitters == 1)
                            assert_true(bounded.census_spared() > substep_particles / 2);
                        assert_true(bounded.census_spared() > substep_particles / 10);
                    }
                }
                assert_true(bounded.bound_misses() == 0);
                assert_true(full.census_spared() == 0);
                ++flames;
            }
    assert_int_equal(flames, 12);
}

// The prefix that can hold the dead as one item of a light pass's job (its
// census, update and removal; the default where it is at most half the
// store), whenever no newborn can die, or never, with the removal split by
// columns between two workers or not (a forced split takes the prefix's
// place), on one worker and two: the states and counters of one worker with
// neither, bit for bit.
static void test_prefix_item(void **) {
    const uint32_t sets[] = {0, FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_TEMPERATURE_FADE,
                             FLAME_EFFECT_BUOYANCY | FLAME_EFFECT_WIND,
                             FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_FIXED_VORTICES};
    TaskSystem two;
    two.use_pool(2);
    int compared = 0;
    for (uint32_t effects : sets)
        for (double jitter : {0.0, 0.5})
            for (int integrator : {0, 2}) {
                Scene s = all_effects_scene();
                s.effects = effects;
                s.params[FLAME_PARAM_SIM_INTEGRATOR] = integrator;
                s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 10.0 / 24;
                s.params[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = jitter;
                s.params[FLAME_PARAM_EMIT_RATE] = 24000;
                s.params[FLAME_PARAM_EMIT_SIZE] = 0.3;
                Simulation one(s, 7, 16384);
                one.force_prefix_item(0);
                one.force_split(0);
                for (int i = 0; i < 20; ++i) one.step(1.0 / 24);
                assert_true(one.particles().count > 8000);
                for (int mode = -1; mode <= 1; ++mode)
                    for (int split = 0; split <= 1; ++split)
                        for (uint32_t threads = 1; threads <= 2; ++threads) {
                            Simulation sim(s, 7, 16384);
                            sim.force_prefix_item(mode);
                            sim.force_split(split);
                            if (threads == 2) {
                                sim.reserve_workers(2);
                                sim.set_tasks(two);
                            }
                            for (int i = 0; i < 20; ++i) sim.step(1.0 / 24);
                            assert_true(sim.state_hash() == one.state_hash());
                            assert_memory_equal(&sim.counters(), &one.counters(), sizeof(Counters));
                            ++compared;
                        }
            }
    assert_int_equal(compared, 192);
}

// The default's choice of the removal's split (Simulation::pointwise_substep):
// on two workers, with lifetimes jittered (over split_moves survivors moved a
// removal), a store below split_force_min particles splits without a force
// and not with buoyancy; one worker never splits, nor two without jitter
// (nothing moves). No test of the same bits sees this choice.
static void test_split_choice(void **) {
    TaskSystem two;
    two.use_pool(2);
    for (uint32_t effects : {0u, uint32_t{FLAME_EFFECT_BUOYANCY}})
        for (double jitter : {0.0, 0.5})
            for (uint32_t threads = 1; threads <= 2; ++threads) {
                Scene s = all_effects_scene();
                s.effects = effects;
                s.params[FLAME_PARAM_SIM_INTEGRATOR] = 0;
                s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 10.0 / 24;
                s.params[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] = jitter;
                s.params[FLAME_PARAM_EMIT_RATE] = 120000;
                s.params[FLAME_PARAM_EMIT_SIZE] = 0.3;
                Simulation sim(s, 3, 65536);
                if (threads == 2) {
                    sim.reserve_workers(2);
                    sim.set_tasks(two);
                }
                for (int i = 0; i < 20; ++i) sim.step(1.0 / 24);
                assert_true(sim.particles().count > 40000 && sim.particles().count < Simulation::split_store_with_force());
                const bool want = threads == 2 && jitter > 0.0 && effects == 0;
                if (want) assert_true(sim.split_removals() > 5);
                else assert_int_equal(sim.split_removals(), 0);
            }
}

// The prefix item's weight: its ticks a particle against a particle born
// before the substep alone, smoothed a quarter a pass, from 1 to max_weight, kept
// where a pass had no range of either kind.
static void test_prefix_weight(void **) {
    using RC = Simulation::RangeCosts;
    RC c[2];
    c[0].add_prefix(2000, 8000);       // 4 ticks a particle
    c[0].add(2000, 6000, 9000, 4000);  // old alone: 1 tick a particle
    c[1].add(6000, 9000, 9000, 3000);
    assert_true(std::fabs(Simulation::next_prefix_weight(c, 2, 1.0) - (0.75 + 0.25 * 4.0)) < 1e-12);
    double w = 2.0;
    for (int i = 0; i < 60; ++i) w = Simulation::next_prefix_weight(c, 2, w);
    assert_true(std::fabs(w - 4.0) < 1e-6);
    RC heavy[1], light[1], no_prefix[1], no_old[1];
    heavy[0].add_prefix(10, 1000000);
    heavy[0].add(10, 20, 30, 10);
    assert_true(std::fabs(Simulation::next_prefix_weight(heavy, 1, 4.0) - (3.0 + 0.25 * Simulation::max_weight)) <
                1e-12);
    light[0].add_prefix(100, 10);
    light[0].add(100, 200, 300, 100);
    assert_true(std::fabs(Simulation::next_prefix_weight(light, 1, 4.0) - (3.0 + 0.25)) < 1e-12);
    no_prefix[0].add(0, 100, 200, 100);
    assert_true(Simulation::next_prefix_weight(no_prefix, 1, 5.0) == 5.0);
    no_old[0].add_prefix(100, 1000);
    assert_true(Simulation::next_prefix_weight(no_old, 1, 6.0) == 6.0);
}

// Emitters of every shape, several in one scene: each particle's identity
// names its emitter, positions lie in the shape, counts add up.
static void test_emitters(void **) {
    Scene s = test::quiet_scene();
    s.params[FLAME_PARAM_EMIT_RATE] = 100;
    s.params[FLAME_PARAM_EMIT_SIZE] = 0.2;
    s.params[FLAME_PARAM_PARTICLE_LIFETIME] = 1.0;
    s.emitters[0].centre = {0, 0, 0};
    const EmitterShape shapes[] = {EmitterShape::point, EmitterShape::disk, EmitterShape::line,
                                   EmitterShape::box};
    for (int i = 0; i < 4; ++i) {
        EmitterSpec e;
        e.shape = shapes[i];
        e.centre = {1.0 + i, 0, 0};
        e.size = 0.4;
        e.rate = 50;
        e.grid = 4;
        e.jitter = 1;
        s.emitters.push_back(e);
    }
    Simulation sim(s, 2, 4096);
    sim.step(0.5);
    const ParticleStore &p = sim.particles();
    assert_int_equal(p.count, 50 + 4 * 25);
    uint32_t per[5] = {0, 0, 0, 0, 0};
    for (uint32_t i = 0; i < p.count; ++i) {
        const uint32_t e = static_cast<uint32_t>(p.id[i] >> 48);
        assert_true(e < 5);
        ++per[e];
        const double dx = p.x[i] - (e == 0 ? 0.0 : e), dy = p.y[i], dz = p.z[i];
        switch (e) {
        case 0: assert_true(std::fabs(dx) <= 0.1 && std::fabs(dz) <= 0.1 && dy == 0); break;
        case 1: assert_true(dx == 0 && dy == 0 && dz == 0); break;
        case 2: assert_true(std::hypot(dx, dz) <= 0.2 && dy == 0); break;
        case 3: assert_true(std::fabs(dx) <= 0.2 && dy == 0 && dz == 0); break;
        case 4: assert_true(std::fabs(dx) <= 0.2 && std::fabs(dy) <= 0.2 && std::fabs(dz) <= 0.2); break;
        }
    }
    assert_int_equal(per[0], 50);
    for (int e = 1; e < 5; ++e) assert_int_equal(per[e], 25);
}

static void set_rotation_y90_translated(float m[16], float tx) {
    // Column-major: flame x -> world -z, flame z -> world x, then + (tx, 0, 0).
    const float r[16] = {0, 0, -1, 0, 0, 1, 0, 0, 1, 0, 0, 0, tx, 0, 0, 1};
    std::memcpy(m, r, sizeof r);
}

// The transform places the flame: particles come out in world space, the wind
// is world space, rendering with the camera moved along gives the same image.
static void test_transform(void **) {
    flame_t *f = nullptr;
    assert_ok(flame_create(nullptr, &f));
    assert_ok(flame_set_effects(f, FLAME_EFFECT_WIND));
    assert_ok(flame_set_param(f, FLAME_PARAM_EMIT_SIZE, 0));
    assert_ok(flame_set_param(f, FLAME_PARAM_PARTICLE_LIFETIME, 2.0));
    assert_ok(flame_set_param(f, FLAME_PARAM_WIND_X, 1.0));
    float m[16];
    set_rotation_y90_translated(m, 5.0f);
    assert_ok(flame_set_transform(f, m));
    assert_ok(flame_step(f, 0.5));
    std::vector<float> pos(3 * flame_particle_count(f));
    uint32_t n = 0;
    assert_ok(flame_get_particles(f, pos.data(), nullptr, flame_particle_count(f), &n));
    assert_true(n > 0);
    // Particle 0, born at t = 0 at the flame's origin = world (5, 0, 0), blown
    // along world +x for 0.5 s.
    assert_near(pos[0], 5.5, 1e-6);
    assert_near(pos[1], 0.0, 1e-6);
    assert_near(pos[2], 0.0, 1e-6);
    // Bad matrices are refused and change nothing.
    uint64_t h0 = 0, h1 = 1;
    assert_ok(flame_state_hash(f, &h0));
    float bad[16];
    std::memcpy(bad, m, sizeof bad);
    bad[3] = 0.5f;
    assert_int_equal(flame_set_transform(f, bad), FLAME_ERR_INVALID_ARGUMENT);
    std::memcpy(bad, m, sizeof bad);
    bad[0] = bad[2] = 0; bad[8] = bad[10] = 0;  // singular
    assert_int_equal(flame_set_transform(f, bad), FLAME_ERR_INVALID_ARGUMENT);
    assert_non_null(std::strstr(flame_last_error(f), "singular"));
    std::memcpy(bad, m, sizeof bad);
    bad[5] = NAN;
    assert_int_equal(flame_set_transform(f, bad), FLAME_ERR_INVALID_ARGUMENT);
    // Finite but far out: world positions (floats) could overflow.
    std::memcpy(bad, m, sizeof bad);
    bad[12] = 1e30f;
    assert_int_equal(flame_set_transform(f, bad), FLAME_ERR_INVALID_ARGUMENT);
    assert_non_null(std::strstr(flame_last_error(f), "m[12]"));
    std::memcpy(bad, m, sizeof bad);
    bad[5] *= 1e10f;  // the y axis scaled
    assert_int_equal(flame_set_transform(f, bad), FLAME_ERR_INVALID_ARGUMENT);
    assert_ok(flame_state_hash(f, &h1));
    assert_true(h0 == h1);
    flame_destroy(f);

    // A candle moved by (5, 0, 0), or by (1e6, 0, 0) where a float's step is
    // 0.0625 units (wider than the candle), and seen by the default camera
    // (which moves with it) renders the same image as the candle at the
    // origin: the renderer takes eye positions in double from the flame's
    // frame, so the flame keeps its shape.
    for (float far : {5.0f, 1e6f}) {
    flame_t *a = nullptr, *b = nullptr;
    assert_ok(flame_create(nullptr, &a));
    assert_ok(flame_create(nullptr, &b));
    const float shift[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, far, 0, 0, 1};
    assert_ok(flame_set_transform(b, shift));
    for (int i = 0; i < 24; ++i) {
        assert_ok(flame_step(a, 1.0 / 24));
        assert_ok(flame_step(b, 1.0 / 24));
    }
    flame_camera ca, cb;
    assert_ok(flame_default_camera(a, 1.0f, &ca));
    assert_ok(flame_default_camera(b, 1.0f, &cb));
    std::vector<uint8_t> ia(64 * 64 * 4), ib(64 * 64 * 4);
    assert_ok(flame_render_rgba(a, &ca, ia.data(), 64, 64, 256));
    assert_ok(flame_render_rgba(b, &cb, ib.data(), 64, 64, 256));
    int lit = 0;
    for (size_t i = 0; i < ia.size(); ++i) {
        assert_true(std::abs(ia[i] - ib[i]) <= 1);
        lit += ia[i] > 0;
    }
    assert_true(lit > 100);
    flame_destroy(a);
    flame_destroy(b);
    }
}

// render.accumulate = 0: each triangle replaces what lies under it, so two
// coincident identical particles look like one (paper Fig. 16).
static void test_no_accumulation(void **) {
    Scene s = test::quiet_scene();
    s.params[FLAME_PARAM_EMIT_RATE] = 1e7;  // births 1e-7 s apart, all at the origin
    s.params[FLAME_PARAM_COLOR_THRESHOLD] = 1e-9;
    s.params[FLAME_PARAM_COLOR_R] = 0.3;
    s.params[FLAME_PARAM_RENDER_RADIUS] = 0.5;
    std::vector<uint8_t> img[3];
    const int counts[3] = {1, 2, 2};
    for (int run = 0; run < 3; ++run) {
        Scene r = s;
        r.params[FLAME_PARAM_RENDER_ACCUMULATE] = run == 2 ? 0 : 1;
        // Build through the C API's preset path is not possible for a test
        // scene: render through the internal renderer instead.
        Simulation sim(r, 1, 16);
        sim.step((counts[run] - 0.5) * 1e-7);
        assert_int_equal(sim.particles().count, counts[run]);
        flame_camera cam;
        assert_true(camera_look_at(cam, {0, 0, 4}, {0, 0, 0}, {0, 1, 0}, 40, 1, 0.1, 100).empty());
        RenderScratch scratch(16);
        img[run].resize(64 * 64 * 4);
        render_rgba(sim, cam, img[run].data(), 64, 64, 256, scratch);
    }
    int doubled = 0;
    for (size_t i = 0; i < img[0].size(); ++i) {
        assert_true(std::abs(img[2][i] - img[0][i]) <= 1);  // replace: like one
        doubled += img[1][i] > img[0][i] + 1;                // add: brighter
    }
    assert_true(doubled > 100);
}

int main(void) {
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_disabled_equals_zero_strength),
        cmocka_unit_test(test_nothing_enabled),
        cmocka_unit_test(test_fade_is_the_curve),
        cmocka_unit_test(test_vortex_grid_exact),
        cmocka_unit_test(test_one_pass_equals_staged),
        cmocka_unit_test(test_unwritten_components),
        cmocka_unit_test(test_weighted_split),
        cmocka_unit_test(test_newborn_weight),
        cmocka_unit_test(test_census_bound),
        cmocka_unit_test(test_prefix_item),
        cmocka_unit_test(test_split_choice),
        cmocka_unit_test(test_prefix_weight),
        cmocka_unit_test(test_emitters),
        cmocka_unit_test(test_transform),
        cmocka_unit_test(test_no_accumulation),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
