// The simulation (MODEL.md sections 1 to 3): a vortex field and particles that
// it, buoyancy and their interaction move, in continuous time with substeps.
// The step is assembled from the scene's enabled effects only.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "barnes_hut.hpp"
#include "memory.hpp"
#include "emitter.hpp"
#include "interaction.hpp"
#include "particles.hpp"
#include "scene.hpp"
#include "tasks.hpp"
#include "vortex_field.hpp"
#include "vortex_grid.hpp"
#include "vortex_kernel.hpp"

namespace flame3d {

// What the work cost (flame_stats).
struct Counters {
    uint64_t force = 0, vortex = 0, pairs = 0, buoyancy = 0, wind = 0, drift = 0, nodes = 0;
};

// One evaluation of F for every particle: where the particles are and when.
// Particle i's update runs over [max(t0, birth_i), t1]; a stage at fraction c
// of it is at time t0 + c (t1 - t0) for those alive before the substep and at
// birth_i + c (t1 - birth_i) for the newborns (from first_newborn on).
struct Stage {
    const double *x, *y, *z;
    double c, t0, t1;
    uint32_t first_newborn;
    // Stage by stage (evaluate()), its first pass, which zeroes (vx, vy,
    // vz) over each range, finds which particles are dead at t1 there too
    // (ParticleStore::census, per worker into deaths_): the first evaluation
    // of a substep. The one-pass substep takes the census itself, a range at
    // a time, and sets this on no stage.
    bool census = false;
    double common_time() const { return t0 + c * (t1 - t0); }
    double newborn_time(double birth) const { return birth + c * (t1 - birth); }
};

// A stage's terms that act on each particle alone (all but the
// interaction), prepared on the calling thread: what every range reads.
struct PreparedStage {
    Stage g;
    uint32_t vortices = 0;  // the vortex term's (0: none to visit)
    VortexLanes lanes{};    // their states at the stage's common time
    VortexField::Selection sel;
    bool grid = false;      // visit those the grid lists
    int curve = 0;          // the buoyancy term's
    double e_max = 0.0, k_a = 0.0, tc = 0.0;
    double wind[3] = {0.0, 0.0, 0.0};  // the wind term's, in the flame's frame
};

class Simulation {
public:
    // Everything is reserved here; step() allocates nothing afterwards.
    // Throws std::bad_alloc.
    Simulation(const Scene &scene, uint64_t seed, uint32_t capacity);

    // Back to t = 0: no particles, the first vortex generation redrawn.
    void reset();
    // Advance by dt >= 0 (finite) in equal substeps of at most max_substep().
    void step(double dt);
    // The longest substep: sim.max_substep, and no longer than the shortest
    // vortex lifetime so that a vortex is reborn at most once in a substep.
    double max_substep() const;

    // Store a value param_check() accepted. May allocate (vortex.count).
    void set_param(int id, double value);
    // Enable exactly these FLAME_EFFECT_* bits (checked by the caller).
    void set_effects(uint32_t mask);
    uint32_t effects() const { return effects_; }
    // World from flame frame, column-major affine, checked by the caller; and
    // its inverse's linear part (for the wind), row-major.
    void set_transform(const float world_from_flame[16], const double flame_from_world[9]);
    const float *transform() const { return world_from_flame_; }
    Vec3 to_world(Vec3 p) const;
    Vec3 direction_to_world(Vec3 d) const;

    // Run the step's parallel parts on these workers (TaskSystem::serial()
    // until set); it must outlive the simulation or the next set_tasks, and
    // reserve_workers(tasks.workers()) must have been called first.
    void set_tasks(const TaskSystem &tasks) { tasks_ = &tasks; }
    // Per-worker scratch for `workers` workers; only grows. May throw
    // std::bad_alloc, leaving the simulation as it was.
    void reserve_workers(uint32_t workers);
    const TaskSystem &tasks() const { return *tasks_; }

    // Select vortices with the grid (true) or visit every vortex (false):
    // the same velocities bit for bit. Automatic by default.
    void force_vortex_grid(int mode) { grid_mode_ = mode; }
    // Evaluate stage by stage even where every term is pointwise (tests: the
    // one-pass substep must give the same bits).
    void force_staged(bool on) { force_staged_ = on; }
    // The one-pass substep's removal split between two workers, each moving
    // half of the columns (1), never (0), or with more than one worker
    // where the last substep moved at least split_moves survivors, no term
    // writes a velocity or the store holds split_force_min particles, and
    // the prefix item is not forced (-1, the default); where split, the
    // prefix is not an item: the same bits every way.
    void force_split(int mode) { split_mode_ = mode; }
    // The census over the prefix that can hold the dead alone (true, the
    // default: mortal_prefix), or over every particle (tests: the same bits).
    void force_census_bound(bool on) { census_bound_ = on; }
    // Tests: the census also over the rest, counting the dead found there
    // (bound_misses(): 0 unless the bound is wrong; they are not removed).
    void check_census_bound(bool on) { check_bound_ = on; }
    uint64_t bound_misses() const { return bound_misses_; }
    // Particle-substeps whose census the bound spared (tests: that it bounds).
    uint64_t census_spared() const { return census_spared_; }
    // Substeps whose removal was split between two workers (tests: the
    // default's choice), and the least store that splits with a force.
    uint64_t split_removals() const { return split_removals_; }
    static uint32_t split_store_with_force() { return split_force_min; }
    // The prefix that can hold the dead taken through its census, update
    // and removal as one item of the light pass's job: where no newborn can
    // die and it is at most one worker's share by its measured cost (-1,
    // the default), wherever no newborn can die (1), never (0), but never
    // where the removal is split (force_split): the same bits every way.
    void force_prefix_item(int mode) { prefix_mode_ = mode; }
    // The store's columns back to the front of their storage a pair a step
    // from ParticleStore::stagger_min particles on (0, the default), all
    // that can as soon as they can (1), only when they must (2), or a pair a
    // step at any count (3): the same bits every way
    // (ParticleStore::front_pairs).
    void force_front(int mode) { particles_.front_mode = mode; }
    // A light pass's newborns each counted as `weight` particles of its
    // split (> 0), not as measured (0, the default): the same bits any way.
    void pin_newborn_weight(double weight) { pinned_weight_ = weight; }
    // The cost of a pointwise pass's ranges (with more than one worker),
    // per worker: ranges of particles born before the substep alone, and
    // those with newborns (born() and the newborns' own times cost more:
    // with the ranges split as particles, a profile of two threads at 10^4,
    // no force, gave the births 14.6% of the samples on the worker whose
    // share held the newborns and 6.1% on the other). Clock ticks; their sum
    // weighs a newborn for the next split.
    struct alignas(64) RangeCosts {
        uint64_t old_alone = 0, old_alone_ticks = 0, old_mixed = 0, newborns = 0, mixed_ticks = 0;
        uint64_t prefix = 0, prefix_ticks = 0;  // the prefix item's particles
        void add_prefix(uint32_t n, uint64_t t) {
            prefix += n;
            prefix_ticks += t;
        }
        void add(uint32_t b, uint32_t e, uint32_t first, uint64_t t) {
            if (e <= first) {
                old_alone += e - b;
                old_alone_ticks += t;
            } else {
                const uint32_t m = std::max(b, first);
                old_mixed += m - b;
                newborns += e - m;
                mixed_ticks += t;
            }
        }
    };
    // The next weight of a newborn from the workers' costs of a pass and
    // the last weight: those of old particles alone give a particle's cost,
    // the others then a newborn's; smoothed (a range preempted once is one
    // sample of four), from 1 to max_weight (a particle born before may
    // cost next to nothing: no force, the census not its to do); the last
    // where a pass had no range of either kind.
    static constexpr double max_weight = 1024.0;
    static double next_newborn_weight(const RangeCosts *costs, uint32_t workers, double last);
    // The same for a particle of the prefix item (pointwise_substep): its
    // census, plan, update and the compaction's share, against a particle
    // born before the substep, from 1 to max_weight.
    static double next_prefix_weight(const RangeCosts *costs, uint32_t workers, double last);

    const Scene &scene() const { return scene_; }
    const ParticleStore &particles() const { return particles_; }
    const VortexField &field() const { return field_; }
    uint64_t seed() const { return seed_; }
    double time() const { return time_; }
    uint64_t substeps() const { return substeps_; }
    uint64_t emitted() const { return emitted_; }
    uint64_t dropped() const { return dropped_; }
    const Counters &counters() const { return counters_; }
    uint64_t state_hash() const;

    // e(t) of live particle i now.
    double temperature_of(uint32_t i) const;
    // The coincidence distance of the interaction: tiny against the scene.
    double coincidence_distance() const { return 1e-9 * scene_.length_scale; }

private:
    // The terms of F, in the order they are added.
    enum class Term : uint8_t { vortex, buoyancy, interaction, wind };
    void rebuild_pipeline();
    void substep(double t0, double t1);
    void emit(double t1);
    void born(uint32_t b, uint32_t e);
    // The least lifetime of a particle born with the present parameters.
    double least_new_lifetime() const;
    // The particles born before the substep that can be dead at t1 are
    // among [0, P): P, or the store's count where a newborn could die.
    uint32_t mortal_prefix(double t0, double t1, uint32_t first) const;
    void note_bound_misses();
    VortexField::Selection vortex_selection() const;
    // The stages of the integrator over some particles: each(f) runs f(b, e)
    // over them, eval(k) sets (vx, vy, vz) = F there at stage k (0 at the
    // substep's start, 1 half way, 2 at its end).
    template <class Each, class Eval>
    void integrate(double t0, double t1, Each &&each, Eval &&eval);
    // Every term acts on each particle alone: the whole substep of a range
    // runs in one pass (pointwise_substep), else stage by stage.
    void pointwise_substep(double t0, double t1, uint32_t first);
    void staged_substep(double t0, double t1, uint32_t first);
    template <class Update>
    void update_and_remove(const ParticleStore::Removal &removal, uint32_t n, uint32_t min_range, bool light,
                           Update &&update);
    // The stage's pointwise terms prepared (the vortex states at its time
    // into `lanes`, the grid built once a substep) and counted.
    PreparedStage prepare(const Stage &g, VortexArrays &lanes);
    // What one evaluation of it costs, into counters_ (flame_stats).
    void count(const PreparedStage &p);
    // F at a stage into (vx, vy, vz): the sum of the enabled terms, each in a
    // pass of its own (the interaction's forces are scattered).
    void evaluate(const Stage &st);
    // (vx, vy, vz) = 0 over [b, e), and the census there if g.census.
    void clear_velocities(const Stage &g, uint32_t b, uint32_t e, uint32_t worker);
    void advance(double t0, double t1, uint32_t first_newborn, uint32_t b, uint32_t e);
    // The pointwise terms add their velocities over [b, e): one, or all.
    void vortex_range(const PreparedStage &p, uint32_t b, uint32_t e, uint32_t worker);
    void buoyancy_range(const PreparedStage &p, uint32_t b, uint32_t e);
    void wind_range(const PreparedStage &p, uint32_t b, uint32_t e);
    void add_term(Term t, const PreparedStage &p, uint32_t b, uint32_t e, uint32_t worker);
    // The interaction: all pairs, or Barnes-Hut; over every particle.
    void interaction_term(const Stage &st);
    // The least particles a task gets: below this the pool's wake-up costs
    // more than the work (light: a few flops a particle; heavy: a vortex sum).
    static constexpr uint32_t min_range_light = 2048, min_range_heavy = 256, min_range_births = 128;
    // The particles of a range that a pointwise substep takes through all
    // its stages at a time: their columns (96 KB) stay in the second-level
    // cache from stage to stage. Side by side with 256 (its columns in the
    // first-level cache), light steps of 10^4 took 3-5% less time, of 10^6
    // the same or less (two builds side by side in one process, CPUs far apart).
    static constexpr uint32_t pointwise_block = 1024;
    RangeCosts range_costs_[TaskSystem::max_workers];
    double newborn_weight_ = 1.0;  // a newborn as this many particles of a split
    double prefix_weight_ = 1.0;   // a particle of the prefix item as this many
    double pinned_weight_ = 0.0;   // > 0: that weight, not measured (tests)
    // A removal that moves this many survivors is split between two
    // workers (pointwise_substep), where no term writes a velocity (the
    // update does nothing) or the store has split_force_min particles:
    // with a force and fewer, the first worker's update leaves the columns
    // in its cache, and the split had the other fetch half of them across
    // (with buoyancy or wind at 10^5, the CPUs far, 3% to 8% slower).
    static constexpr uint32_t split_moves = 8192, split_force_min = uint32_t{1} << 18;
    // What a worker counted, summed after the parallel part: integers, so the
    // totals are the same for any split.
    struct alignas(64) WorkerCounts {  // a cache line each: updated a particle at a time
        uint64_t vortex = 0, drift = 0;
    };
    WorkerCounts worker_counts_[TaskSystem::max_workers];
    struct alignas(64) WorkerDeaths : Deaths {
        uint64_t beyond = 0;  // the dead found past the bound (check_census_bound)
    };
    WorkerDeaths deaths_[TaskSystem::max_workers];

    Scene scene_;
    uint64_t seed_;
    uint32_t effects_;
    Term terms_[4];
    int term_count_ = 0;
    bool pointwise_ = true;            // no interaction term
    // The velocity's components that some enabled term writes (bit 0 x, 1
    // y, 2 z), and whether one reads the positions (rebuild_pipeline): the
    // others are neither cleared nor integrated, their coordinates not
    // advanced, and the stage positions are not made for terms that do not
    // read them.
    unsigned written_ = 7;
    bool positional_ = true;
    bool force_staged_ = false;
    int split_mode_ = -1;
    uint32_t last_moves_ = 0;          // survivors the last substep's removal moved
    // Every stored particle's lifetime is at least least_lifetime_, every
    // substep since the reset at most longest_substep_ long (mortal_prefix).
    double least_lifetime_ = 0.0, longest_substep_ = 0.0;
    bool interleaved_ = false;  // some substep since the reset stored births of two emitters
    bool front_pair_free_ = true;  // no pair of the store's columns went to the front by choice this step
    bool census_bound_ = true, check_bound_ = false;
    int prefix_mode_ = -1;
    uint64_t bound_misses_ = 0, census_spared_ = 0, split_removals_ = 0;
    VortexField field_;
    Vector<Emitter> emitters_;
    // A substep's births: emitter `emitter`'s particles k0 .. k0 + count - 1
    // at the store's places at .. at + count - 1 (emit() plans them, born()
    // makes them); one run an emitter at most.
    struct BirthRun {
        uint32_t emitter, at, count;
        uint64_t k0;
        EmitterSpec spec;
    };
    Vector<BirthRun> birth_runs_;
    uint32_t birth_run_count_ = 0;
    ParticleStore particles_;
    Vector<VortexState> states_;  // scratch, room for every vortex
    VortexArrays lanes_[3];            // states_ as arrays, a stage each (vortex_kernel.hpp)
    Vector<Box> bounds_;          // scratch, room for every vortex
    VortexGrid grid_;
    InteractionTree tree_;
    ExactInteraction exact_;
    const TaskSystem *tasks_ = &TaskSystem::serial();
    int grid_mode_ = -1;               // -1 automatic, 0 never, 1 always
    bool grid_built_ = false;          // the grid indexes this substep's vortices
    float world_from_flame_[16];
    double flame_from_world_[9];
    double time_ = 0.0;
    uint64_t substeps_ = 0, emitted_ = 0, dropped_ = 0;
    Counters counters_;
};

}  // namespace flame3d
