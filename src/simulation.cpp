#include "simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>
#if defined(__x86_64__) || defined(__i386__)
#include <x86intrin.h>
#endif

#include "buoyancy.hpp"
#include "interaction.hpp"

namespace flame3d {

namespace {
// Below this many vortices, visiting all is as cheap as the grid.
constexpr uint32_t grid_threshold = 32;

// The update of [b, e): P += h_i dP/dt, h_i = t1 - max(t0, birth_i), the
// coordinates of mask M only (bit 0 x, 1 y, 2 z: those whose velocity some
// term writes). Unaliased arrays, so that it is vectorised (the same
// operations on each particle); the coordinates in one loop (a loop each
// made a step of buoyancy and wind at 10^4 14% slower).
template <unsigned M>
void advance_masked(double *__restrict x, double *__restrict y, double *__restrict z,
                    const double *__restrict vx, const double *__restrict vy, const double *__restrict vz,
                    const double *__restrict birth, double t0, double t1, uint32_t first_newborn,
                    uint32_t b, uint32_t e) {
    // Those born before t0 all over [t0, t1]: birth not read.
    const double h0 = t1 - t0;
    const uint32_t m = std::min(std::max(b, first_newborn), e);
    for (uint32_t i = b; i < m; ++i) {
        if constexpr ((M & 1u) != 0) x[i] += vx[i] * h0;
        if constexpr ((M & 2u) != 0) y[i] += vy[i] * h0;
        if constexpr ((M & 4u) != 0) z[i] += vz[i] * h0;
    }
    for (uint32_t i = m; i < e; ++i) {
        const double h = t1 - std::max(t0, birth[i]);
        if constexpr ((M & 1u) != 0) x[i] += vx[i] * h;
        if constexpr ((M & 2u) != 0) y[i] += vy[i] * h;
        if constexpr ((M & 4u) != 0) z[i] += vz[i] * h;
    }
}

// f(std::integral_constant<unsigned, mask>) for a mask of three bits known
// only at run time.
template <class F>
void with_mask(unsigned mask, F &&f) {
    switch (mask & 7u) {
    case 0: f(std::integral_constant<unsigned, 0>{}); break;
    case 1: f(std::integral_constant<unsigned, 1>{}); break;
    case 2: f(std::integral_constant<unsigned, 2>{}); break;
    case 3: f(std::integral_constant<unsigned, 3>{}); break;
    case 4: f(std::integral_constant<unsigned, 4>{}); break;
    case 5: f(std::integral_constant<unsigned, 5>{}); break;
    case 6: f(std::integral_constant<unsigned, 6>{}); break;
    default: f(std::integral_constant<unsigned, 7>{}); break;
    }
}

// A clock for the split's costs only (never for a result): the time-stamp
// counter where there is one (a few nanoseconds a read), else steady_clock.
uint64_t ticks() {
#if defined(__x86_64__) || defined(__i386__)
    return __rdtsc();
#else
    return static_cast<uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
#endif
}
}  // namespace

Simulation::Simulation(const Scene &scene, uint64_t seed, uint32_t capacity)
    : scene_(scene), seed_(seed), effects_(scene.effects) {
    particles_.reserve(capacity);
    const auto max_vortices =
        static_cast<uint32_t>(param_info(FLAME_PARAM_VORTEX_COUNT).max_value) +
        static_cast<uint32_t>(scene_.fixed.size());
    states_.reserve(max_vortices);
    for (VortexArrays &l : lanes_) l.reserve(max_vortices);
    bounds_.resize(max_vortices);
    grid_.reserve(max_vortices);
    tree_.reserve(capacity);
    exact_.reserve(capacity);
    emitters_.resize(scene_.emitters.size());
    birth_runs_.resize(scene_.emitters.size());
    set_transform(nullptr, nullptr);
    set_effects(effects_ | (scene_.params[FLAME_PARAM_TEMPERATURE_CURVE] == 1.0
                                ? uint32_t{FLAME_EFFECT_TEMPERATURE_FADE} : 0u));
    reset();
}

void Simulation::reset() {
    time_ = 0.0;
    substeps_ = emitted_ = dropped_ = 0;
    last_moves_ = 0;
    newborn_weight_ = prefix_weight_ = 1.0;
    least_lifetime_ = std::numeric_limits<double>::infinity();
    longest_substep_ = 0.0;
    interleaved_ = false;
    bound_misses_ = census_spared_ = 0;
    counters_ = Counters();
    particles_.clear();
    field_.reset(scene_, seed_, 0.0);
    states_.resize(field_.size());
    for (uint32_t e = 0; e < emitters_.size(); ++e)
        emitters_[e].reset(0.0, Emitter::spec(scene_, e).rate);
}

void Simulation::set_param(int id, double value) {
    if (id == FLAME_PARAM_VORTEX_COUNT) {
        // The one change that allocates: done first, so that if it throws the
        // value is not stored either (std::vector::resize is all or nothing;
        // states_ has room for the maximum since construction).
        field_.resize(scene_, seed_, time_, static_cast<uint32_t>(value));
        states_.resize(field_.size());
    } else if (id == FLAME_PARAM_EMIT_RATE) {
        emitters_[0].set_rate(time_, value);
    }
    scene_.params.v[id] = value;
    if (id == FLAME_PARAM_TEMPERATURE_CURVE)
        effects_ = (effects_ & ~uint32_t{FLAME_EFFECT_TEMPERATURE_FADE}) |
                   (value == 1.0 ? uint32_t{FLAME_EFFECT_TEMPERATURE_FADE} : 0u);
}

void Simulation::reserve_workers(uint32_t workers) {
    tree_.reserve_workers(workers);
}

void Simulation::set_effects(uint32_t mask) {
    effects_ = mask;
    // The fade is the temperature curve: one setting, two names.
    scene_.params[FLAME_PARAM_TEMPERATURE_CURVE] = (mask & FLAME_EFFECT_TEMPERATURE_FADE) ? 1.0 : 0.0;
    rebuild_pipeline();
}

// The step's force terms: only those of enabled effects exist, so a disabled
// effect costs no work and no branch per particle.
void Simulation::rebuild_pipeline() {
    term_count_ = 0;
    if (effects_ & (FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_FIXED_VORTICES)) terms_[term_count_++] = Term::vortex;
    if (effects_ & FLAME_EFFECT_BUOYANCY) terms_[term_count_++] = Term::buoyancy;
    if (effects_ & FLAME_EFFECT_INTERACTION) terms_[term_count_++] = Term::interaction;
    if (effects_ & FLAME_EFFECT_WIND) terms_[term_count_++] = Term::wind;
    pointwise_ = (effects_ & FLAME_EFFECT_INTERACTION) == 0;
    // The vortices and the interaction read the positions and write every
    // component, the wind writes every one, the buoyancy the vertical one.
    // A component no term writes stays 0 over the substep: x + 0 h is x (but
    // that -0.0 would become +0.0), so it is left as it is, at no cost (a
    // light step of births and deaths alone had spent about half its time
    // clearing and adding zero velocities).
    positional_ = (effects_ & (FLAME_EFFECT_RANDOM_VORTICES | FLAME_EFFECT_FIXED_VORTICES |
                               FLAME_EFFECT_INTERACTION)) != 0;
    written_ = positional_ || (effects_ & FLAME_EFFECT_WIND) ? 7u : (effects_ & FLAME_EFFECT_BUOYANCY) ? 2u : 0u;
}

// The update of [b, e): P += h_i dP/dt, the components that some term writes.
void Simulation::advance(double t0, double t1, uint32_t first_newborn, uint32_t b, uint32_t e) {
    ParticleStore &s = particles_;
    with_mask(written_, [&](auto mask) {
        advance_masked<decltype(mask)::value>(s.x.data(), s.y.data(), s.z.data(), s.vx.data(), s.vy.data(),
                                              s.vz.data(), s.birth.data(), t0, t1, first_newborn, b, e);
    });
}

void Simulation::set_transform(const float m[16], const double inv[9]) {
    static const float identity[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
    static const double identity3[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    std::memcpy(world_from_flame_, m ? m : identity, sizeof world_from_flame_);
    std::memcpy(flame_from_world_, m ? inv : identity3, sizeof flame_from_world_);
}

Vec3 Simulation::to_world(Vec3 p) const {
    const float *m = world_from_flame_;
    return {m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12], m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13],
            m[2] * p.x + m[6] * p.y + m[10] * p.z + m[14]};
}

Vec3 Simulation::direction_to_world(Vec3 d) const {
    const float *m = world_from_flame_;
    return {m[0] * d.x + m[4] * d.y + m[8] * d.z, m[1] * d.x + m[5] * d.y + m[9] * d.z,
            m[2] * d.x + m[6] * d.y + m[10] * d.z};
}

double Simulation::max_substep() const {
    const Params &p = scene_.params;
    double h = p[FLAME_PARAM_SIM_MAX_SUBSTEP];
    if (field_.random_count() > 0) h = std::min(h, p[FLAME_PARAM_VORTEX_LIFETIME_MIN]);
    return h;
}

void Simulation::step(double dt) {
    if (!(dt > 0.0)) return;
    const double t_start = time_;
    front_pair_free_ = true;
    const double n = std::ceil(dt / max_substep());
    const auto steps = static_cast<uint64_t>(n);
    double t0 = t_start;
    for (uint64_t i = 1; i <= steps; ++i) {
        // The last substep ends exactly at t_start + dt, so a frame boundary
        // is the same time whatever the substep.
        const double t1 = i == steps ? t_start + dt : t_start + dt * (static_cast<double>(i) / n);
        substep(t0, t1);
        t0 = t1;
    }
    time_ = t_start + dt;
}

uint64_t Simulation::state_hash() const {
    // FNV-1a over the bytes of the state, in a fixed order.
    uint64_t h = 0xcbf29ce484222325ull;
    auto hash = [&h](const void *data, size_t n) {
        const auto *b = static_cast<const unsigned char *>(data);
        for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 0x100000001b3ull;
    };
    hash(&time_, sizeof time_);
    hash(&substeps_, sizeof substeps_);
    hash(&emitted_, sizeof emitted_);
    hash(&dropped_, sizeof dropped_);
    hash(&effects_, sizeof effects_);
    hash(scene_.params.v, sizeof scene_.params.v);
    hash(world_from_flame_, sizeof world_from_flame_);
    for (const Emitter &e : emitters_) e.hash_into(hash);
    for (const auto &s : field_.slots()) {
        for (const Vortex *v : {&s.current, &s.previous}) {
            const double d[] = {v->centre.x, v->centre.y, v->centre.z, v->axis.x, v->axis.y,
                                v->axis.z, v->radius0, v->core, v->speed0, v->birth, v->lifetime};
            hash(d, sizeof d);
        }
        hash(&s.rebirth, sizeof s.rebirth);
    }
    const ParticleStore &p = particles_;
    hash(&p.count, sizeof p.count);
    for (const auto *v : {&p.x, &p.y, &p.z, &p.birth, &p.lifetime})
        hash(v->data(), p.count * sizeof(double));
    hash(p.id.data(), p.count * sizeof(uint64_t));
    return h;
}

double Simulation::temperature_of(uint32_t i) const {
    const Params &p = scene_.params;
    return temperature(static_cast<int>(p[FLAME_PARAM_TEMPERATURE_CURVE]),
                       p[FLAME_PARAM_TEMPERATURE_MAX], time_ - particles_.birth[i],
                       particles_.lifetime[i]);
}

// Births before t1 not yet emitted (those in [t0, t1) of the substep), each at
// its exact time (MODEL.md section 1), emitter by emitter: their places in
// the store planned here, the particles made by born().
void Simulation::emit(double t1) {
    const Params &p = scene_.params;
    // Births that are sure to be dead at t1 (older than the longest possible
    // lifetime) are emitted and gone: count them without storing them.
    const double T_longest =
        p[FLAME_PARAM_PARTICLE_LIFETIME] * (1.0 + 0.5 * p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER]);
    ParticleStore &s = particles_;
    birth_run_count_ = 0;
    for (uint32_t e = 0; e < emitters_.size(); ++e) {
        Emitter &em = emitters_[e];
        const uint64_t n = em.count_before(t1);
        if (n == 0) continue;
        const uint64_t first = em.next();
        uint64_t lo = 0, hi = n;
        while (lo < hi) {
            const uint64_t mid = lo + (hi - lo) / 2;
            if (t1 - em.birth_time(first + mid) > T_longest) lo = mid + 1; else hi = mid;
        }
        const uint64_t dead = lo, live = n - dead;
        const auto stored = static_cast<uint32_t>(std::min<uint64_t>(live, s.capacity - s.count));
        if (stored > 0) {
            birth_runs_[birth_run_count_++] = {e, s.count, stored, first + dead, Emitter::spec(scene_, e)};
            least_lifetime_ = std::min(least_lifetime_, least_new_lifetime());
        }
        s.count += stored;
        emitted_ += n;
        dropped_ += live - stored;
        em.consume(n);
    }
    interleaved_ = interleaved_ || birth_run_count_ > 1;
}

// The least lifetime a particle born now can have: T_p (1 + J (u - 0.5))
// with u in (0, 1) (Emitter::birth, both paths) is at least T_p (1 - J / 2),
// each operation rounding monotonically; a billionth less, so that no
// rounding of either side matters.
double Simulation::least_new_lifetime() const {
    const Params &p = scene_.params;
    return p[FLAME_PARAM_PARTICLE_LIFETIME] * (1.0 - 0.5 * p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER]) * (1.0 - 1e-9);
}

// [0, P) of the particles born before the substep holds every one that can
// be dead at t1 (the census need look nowhere else), or the whole store
// where a newborn could die in its first substep. Each particle's lifetime
// is at least least_lifetime_, so one born after t1 - least_lifetime_ (less
// a margin for the roundings) is alive at t1. The store is in the order of
// the substeps the particles were born in, each substep's births in [t0,
// t1) but, where several emitters have stored births in one substep, not
// in order among themselves (an emitter's after another's): so birth_i <
// birth_j + H for i < j, with H the longest substep (0 while the births
// have come from one emitter a substep: then the store is in order). The
// bisection's P has birth_P > c (or is the end): then every j >= P has
// birth_j > c - H, so c is t1 - least_lifetime_ + margin + H.
uint32_t Simulation::mortal_prefix(double t0, double t1, uint32_t first) const {
    const ParticleStore &s = particles_;
    const double least = least_lifetime_, longest = longest_substep_;
    if (s.count == 0) return 0;
    const double margin = 64.0 * std::numeric_limits<double>::epsilon() * (std::fabs(t1) + least + longest);
    // A newborn's t1 - birth is at most t1 - t0.
    if (!(t1 - t0 + margin < least)) return s.count;
    const double c = t1 - least + margin + (interleaved_ ? longest : 0.0);
    uint32_t lo = 0, hi = first;
    while (lo < hi) {
        const uint32_t mid = lo + (hi - lo) / 2;
        if (s.birth[mid] > c) hi = mid; else lo = mid + 1;
    }
    return lo;
}

// The planned births at places [b, e) of the store. Each birth is a function
// of its index alone (counter-based draws): in parallel, the same particles
// for any split.
void Simulation::born(uint32_t b, uint32_t e) {
    ParticleStore &s = particles_;
    for (uint32_t r = 0; r < birth_run_count_; ++r) {
        const BirthRun &run = birth_runs_[r];
        const uint32_t lo = std::max(b, run.at), hi = std::min(e, run.at + run.count);
        if (lo >= hi) continue;
        emitters_[run.emitter].births(scene_, run.spec, seed_, run.emitter, run.k0 + (lo - run.at), hi - lo,
                                      {s.x.data() + lo, s.y.data() + lo, s.z.data() + lo,
                                       s.birth.data() + lo, s.lifetime.data() + lo, s.id.data() + lo});
    }
}

VortexField::Selection Simulation::vortex_selection() const {
    VortexField::Selection sel;
    sel.fixed = (effects_ & FLAME_EFFECT_FIXED_VORTICES) != 0;
    sel.random = (effects_ & FLAME_EFFECT_RANDOM_VORTICES) != 0;
    sel.fixed_scale = scene_.params[FLAME_PARAM_FIXED_SPEED_SCALE];
    sel.drift = sel.random && (effects_ & FLAME_EFFECT_VORTEX_DRIFT) != 0;
    sel.drift_speed = scene_.params[FLAME_PARAM_VORTEX_DRIFT];
    return sel;
}

// A stage's pointwise terms, prepared: F_s's vortex states at the stage's
// common time (the newborns compute their own in the ranges, each at its own
// time) and the grid that lists them near a place, built once a substep
// over all of it; the buoyancy's and the wind's constants.
PreparedStage Simulation::prepare(const Stage &g, VortexArrays &arrays) {
    PreparedStage p;
    p.g = g;
    const Params &par = scene_.params;
    for (int k = 0; k < term_count_; ++k) {
        switch (terms_[k]) {
        case Term::vortex: {
            p.sel = vortex_selection();
            VortexState *st = states_.data();
            const uint32_t nv = field_.states_at(g.common_time(), p.sel, st);
            if (nv == 0) break;
            p.vortices = nv;
            p.lanes = arrays.lanes(nv);
            for (uint32_t j = 0; j < nv; ++j) p.lanes.set(j, st[j]);
            p.grid = grid_mode_ == 1 || (grid_mode_ == -1 && nv > grid_threshold);
            // The grid holds each vortex's sphere over the whole substep:
            // built once, it serves every stage.
            if (p.grid && !grid_built_) {
                field_.bounds_over(g.t0, g.t1, p.sel, bounds_.data());
                grid_.build(bounds_.data(), nv);
                grid_built_ = true;
            }
            break;
        }
        case Term::buoyancy:
            p.curve = static_cast<int>(par[FLAME_PARAM_TEMPERATURE_CURVE]);
            p.e_max = par[FLAME_PARAM_TEMPERATURE_MAX];
            p.k_a = par[FLAME_PARAM_BUOYANCY_K];
            p.tc = g.common_time();
            break;
        case Term::wind: {
            // A constant wind, given in world space, in the flame's frame.
            const double wx = par[FLAME_PARAM_WIND_X], wy = par[FLAME_PARAM_WIND_Y], wz = par[FLAME_PARAM_WIND_Z];
            const double *m = flame_from_world_;
            p.wind[0] = m[0] * wx + m[1] * wy + m[2] * wz;
            p.wind[1] = m[3] * wx + m[4] * wy + m[5] * wz;
            p.wind[2] = m[6] * wx + m[7] * wy + m[8] * wz;
            break;
        }
        case Term::interaction:
            break;
        }
    }
    return p;
}

// What one evaluation of a prepared stage costs (flame_stats), but the
// grid's visits, which the ranges count per worker.
void Simulation::count(const PreparedStage &p) {
    const uint32_t n = particles_.count;
    counters_.force += n;
    for (int k = 0; k < term_count_; ++k) {
        switch (terms_[k]) {
        case Term::vortex:
            if (p.vortices == 0) break;
            if (p.sel.drift) {
                counters_.drift += field_.random_count();
                if (!p.grid) counters_.drift += field_.random_count() * (n - p.g.first_newborn);
            }
            if (!p.grid) counters_.vortex += uint64_t{n} * p.vortices;
            break;
        case Term::buoyancy: counters_.buoyancy += n; break;
        case Term::wind: counters_.wind += n; break;
        case Term::interaction: break;
        }
    }
}

// F_s over [b, e): the sum of w over the selected vortices, each at the
// particle's stage time. Visits every vortex, or only those the grid lists
// near the particle. The newborns (from first_newborn on) each see the
// vortices at their own time: computed a block of vortices at a time on the
// worker's stack (state_at writes no scratch).
void Simulation::vortex_range(const PreparedStage &p, uint32_t b, uint32_t e, uint32_t worker) {
    const uint32_t nv = p.vortices;
    if (nv == 0 || b >= e) return;
    ParticleStore &s = particles_;
    const Stage &g = p.g;
    auto add = [&s](uint32_t i, Vec3 w) { s.vx[i] += w.x; s.vy[i] += w.y; s.vz[i] += w.z; };
    if (!p.grid) {
        const uint32_t m = std::min(std::max(b, g.first_newborn), e);
        if (b < m)
            vortex_sum(p.lanes, g.x + b, g.y + b, g.z + b, m - b, s.vx.data() + b, s.vy.data() + b,
                       s.vz.data() + b);
        // The newborns own_lanes at once.
        constexpr uint32_t L = own_lanes, block = OwnStates::block;
        OwnStates own;
        for (uint32_t c = m; c < e; c += L) {
            const uint32_t k = std::min(L, e - c);
            double px[L], py[L], pz[L], t[L], wx[L] = {}, wy[L] = {}, wz[L] = {};
            for (uint32_t l = 0; l < L; ++l) {
                const uint32_t i = c + (l < k ? l : 0);
                px[l] = g.x[i]; py[l] = g.y[i]; pz[l] = g.z[i];
                t[l] = g.newborn_time(s.birth[i]);
            }
            for (uint32_t j0 = 0; j0 < nv; j0 += block) {
                const uint32_t mj = std::min(block, nv - j0);
                for (uint32_t j = 0; j < mj; ++j) {
                    VortexState v0 = field_.state_at(j0 + j, t[0], p.sel);
                    own.set(j, 0, v0);
                    for (uint32_t l = 1; l < L; ++l)  // padding lanes repeat lane 0
                        own.set(j, l, l < k ? field_.state_at(j0 + j, t[l], p.sel) : v0);
                }
                vortex_accumulate_own(own, mj, px, py, pz, wx, wy, wz);
            }
            for (uint32_t l = 0; l < k; ++l) add(c + l, {wx[l], wy[l], wz[l]});
        }
        return;
    }
    // Visits are counted per worker and summed after, so the totals do not
    // depend on the split.
    WorkerCounts &c = worker_counts_[worker];
    VortexBlock own;
    for (uint32_t i = b; i < e; ++i) {
        const Vec3 x{g.x[i], g.y[i], g.z[i]};
        uint32_t m;
        const uint32_t *list = grid_.query(x, &m);
        Vec3 w;
        if (i < g.first_newborn) {
            vortex_accumulate(p.lanes, list, m, x, w);
        } else {
            const double t = g.newborn_time(s.birth[i]);
            for (uint32_t j0 = 0; j0 < m; j0 += VortexBlock::size) {
                const uint32_t k = std::min(VortexBlock::size, m - j0);
                const VortexLanes block = own.lanes(k);
                for (uint32_t j = 0; j < k; ++j) block.set(j, field_.state_at(list[j0 + j], t, p.sel));
                vortex_accumulate(block, nullptr, k, x, w);
            }
            c.drift += p.sel.drift ? m : 0;
        }
        add(i, w);
        c.vortex += m;
    }
}

// F_a = k_a e(t) U over [b, e), e at each particle's stage time: those alive
// before the substep at one time, the newborns each at its own (in vectors
// where the CPU allows).
void Simulation::buoyancy_range(const PreparedStage &p, uint32_t b, uint32_t e) {
    ParticleStore &s = particles_;
    const uint32_t m = std::min(std::max(b, p.g.first_newborn), e);
    add_buoyancy(p.curve, p.e_max, p.k_a, p.tc, s.birth.data(), s.lifetime.data(), s.vy.data(), b, m);
    add_newborn_buoyancy(p.curve, p.e_max, p.k_a, p.g.c, p.g.t1, s.birth.data(), s.lifetime.data(),
                         s.vy.data(), m, e);
}

void Simulation::wind_range(const PreparedStage &p, uint32_t b, uint32_t e) {
    ParticleStore &s = particles_;
    const double fx = p.wind[0], fy = p.wind[1], fz = p.wind[2];
    for (uint32_t i = b; i < e; ++i) {
        s.vx[i] += fx; s.vy[i] += fy; s.vz[i] += fz;
    }
}

void Simulation::add_term(Term t, const PreparedStage &p, uint32_t b, uint32_t e, uint32_t worker) {
    switch (t) {
    case Term::vortex: vortex_range(p, b, e, worker); break;
    case Term::buoyancy: buoyancy_range(p, b, e); break;
    case Term::wind: wind_range(p, b, e); break;
    case Term::interaction: break;  // not pointwise: interaction_term
    }
}

// F_r at the stage's positions: the exact all-pairs sum, or Barnes-Hut.
void Simulation::interaction_term(const Stage &g) {
    ParticleStore &s = particles_;
    const double k = scene_.params[FLAME_PARAM_INTERACTION_K];
    const double theta = scene_.params[FLAME_PARAM_INTERACTION_THETA];
    if (theta > 0.0) {
        tree_.build(g.x, g.y, g.z, s.count, coincidence_distance(), *tasks_);
        // Its pairs' lengths within 2^-14 (directions exact): far below theta's error.
        counters_.nodes += tree_.add_forces(k, theta, s.vx.data(), s.vy.data(), s.vz.data(),
                                            &counters_.pairs, *tasks_, Precision::fast);
        return;
    }
    exact_.add(g.x, g.y, g.z, s.count, k, coincidence_distance(), s.vx.data(), s.vy.data(),
               s.vz.data(), *tasks_);
    counters_.pairs += s.count > 0 ? uint64_t{s.count} * (s.count - 1) : 0;
}

void Simulation::clear_velocities(const Stage &g, uint32_t b, uint32_t e, uint32_t worker) {
    ParticleStore &s = particles_;
    if (g.census) deaths_[worker].merge(s.census(g.t1, b, e));
    double *const v[3] = {s.vx.data(), s.vy.data(), s.vz.data()};
    for (int c = 0; c < 3; ++c)
        if (written_ >> c & 1u) std::fill(v[c] + b, v[c] + e, 0.0);
}

// F = 0, then each term added in a pass of its own. The first term zeroes
// each range of the velocities before it adds to it, in its pass (one pass
// over the memory fewer; the same sums, 0 + w first), but for the
// interaction, whose forces are scattered (a tree's leaf, a block of pairs):
// then a pass of its own does it.
void Simulation::evaluate(const Stage &g) {
    ParticleStore &s = particles_;
    const PreparedStage p = prepare(g, lanes_[0]);
    count(p);
    if (term_count_ == 0 || terms_[0] == Term::interaction)
        tasks_->parallel_for_light(s.count, min_range_light,
                                   [&](uint32_t b, uint32_t e, uint32_t worker) { clear_velocities(g, b, e, worker); });
    for (int k = 0; k < term_count_; ++k) {
        const Term t = terms_[k];
        if (t == Term::interaction) {
            interaction_term(g);
            continue;
        }
        auto pass = [&, t, k](uint32_t b, uint32_t e, uint32_t worker) {
            if (k == 0) clear_velocities(g, b, e, worker);
            add_term(t, p, b, e, worker);
        };
        if (t == Term::vortex && p.vortices > 0) tasks_->parallel_for(s.count, min_range_heavy, pass);
        else tasks_->parallel_for_light(s.count, min_range_light, pass);
    }
}

// dP/dt = F(P, t), the force acting as a velocity (MODEL.md section 3,
// "Motion"), integrated by explicit Euler (the paper), the midpoint rule or
// classic RK4 (sim.integrator), each particle from max(t0, its birth) to t1:
// the stages, leaving in (vx, vy, vz) the velocity the update applies. Stage
// positions are X + a h_i k, with k the last stage's velocity (made only
// where a term reads them: then every component is written). Only the
// components some term writes are summed.
template <class Each, class Eval>
void Simulation::integrate(double t0, double t1, Each &&each, Eval &&eval) {
    ParticleStore &s = particles_;
    auto offset = [&](double a) {
        if (!positional_) return;
        each([&](uint32_t b, uint32_t e) {
            for (uint32_t i = b; i < e; ++i) {
                const double d = a * (t1 - std::max(t0, s.birth[i]));
                s.sx[i] = s.x[i] + d * s.vx[i];
                s.sy[i] = s.y[i] + d * s.vy[i];
                s.sz[i] = s.z[i] + d * s.vz[i];
            }
        });
    };
    eval(0);
    switch (static_cast<int>(scene_.params[FLAME_PARAM_SIM_INTEGRATOR])) {
    case 0:  // explicit Euler: X += h k1
        break;
    case 1:  // midpoint: X += h F(X + h/2 k1, t + h/2)
        offset(0.5);
        eval(1);
        break;
    default: {  // RK4: X += h/6 (k1 + 2 k2 + 2 k3 + k4)
        const double w[3] = {2.0, 2.0, 1.0};
        const double a[3] = {0.5, 0.5, 1.0};
        // The sums of the components some term writes, in one loop.
        auto sums = [&](auto &&op) {
            each([&](uint32_t b, uint32_t e) {
                with_mask(written_, [&](auto mask) {
                    constexpr unsigned m = decltype(mask)::value;
                    for (uint32_t i = b; i < e; ++i) {
                        if constexpr ((m & 1u) != 0) op(s.ax[i], s.vx[i]);
                        if constexpr ((m & 2u) != 0) op(s.ay[i], s.vy[i]);
                        if constexpr ((m & 4u) != 0) op(s.az[i], s.vz[i]);
                    }
                });
            });
        };
        sums([](double &acc, double &v) { acc = v; });
        for (int k = 0; k < 3; ++k) {
            offset(a[k]);
            eval(k < 2 ? 1 : 2);
            const double wk = w[k];
            sums([wk](double &acc, double &v) { acc += wk * v; });
        }
        sums([](double &acc, double &v) { v = acc / 6.0; });
        break;
    }
    }
}

namespace {
// The evaluations of each stage an integrator makes.
constexpr int stage_evaluations[3][3] = {{1, 0, 0}, {1, 1, 0}, {1, 2, 1}};
}  // namespace

// Every term acts on each particle alone: each range of particles runs
// through its births (the newborns' part), all the stages and its update, a
// block at a time, in one pass (one job where births and stages took up to
// six, the block's columns in cache from stage to stage, and the newborns
// made by the worker that moves them). The same operations on each particle
// as stage by stage: the same bits. The census looks only at the prefix of
// the store that can hold the dead (mortal_prefix: those old enough to die
// at t1 with the shortest lifetime any has). Where none of the newborns can
// die and that prefix is at most one worker's share, it is one item of the
// job: its census, the removal's plan and its update, and, where the
// survivors move up (the dead among the oldest, the usual case), the
// compaction, all of whose places lie in it, each piece updated just before
// it moves, while the other workers take the rest; the removal is then done
// when the job is. Else the dead are removed after the job: on the calling
// thread, or, with more than one worker where the last substep's removal
// moved at least split_moves survivors, in a job of two items, each moving
// half of the columns (ParticleStore::compact's ColumnHalf). The moves had
// been one worker's beside the others' update (the births and census in a
// pass of their own first, so that the span that moves was known): with no
// force to compute, the moves were the substep's longest part and two
// threads gained little (births, update and deaths alone, lifetimes
// jittered by half, 10^6 particles: 1.35x, split 2.12x; docs/performance.md,
// Scenes of light terms). With a force, the worker that updated the oldest
// has in its cache the columns that move, and the other fetches half of
// them from it: with buoyancy or wind at 10^5, the CPUs far, 3% to 8%
// slower than the prefix item, the same near; so with a force only from split_force_min
// particles on, where the columns come from memory and the split gained
// (buoyancy at 10^6, jitter 0.5: 1.85 -> 1.69 ms, near). A split only where
// the prefix item did not fit a worker's share (its weight measured, the
// item tried again now and then) took the gain without a force at 10^6 from
// 2.08x to 1.89x (the trials) and at 10^5 to none. Where the pool's threads
// sleep (a step once a frame), the two items run on the calling thread
// (TaskSystem::run, a small light job).
void Simulation::pointwise_substep(double t0, double t1, uint32_t first) {
    ParticleStore &s = particles_;
    const int integrator = static_cast<int>(scene_.params[FLAME_PARAM_SIM_INTEGRATOR]);
    const int *evaluations = stage_evaluations[std::min(integrator, 2)];
    const Stage stage[3] = {{s.x.data(), s.y.data(), s.z.data(), 0.0, t0, t1, first},
                            {s.sx.data(), s.sy.data(), s.sz.data(), 0.5, t0, t1, first},
                            {s.sx.data(), s.sy.data(), s.sz.data(), 1.0, t0, t1, first}};
    PreparedStage p[3];
    bool heavy = false;
    for (int k = 0; k < 3; ++k) {
        if (evaluations[k] == 0) continue;
        p[k] = prepare(stage[k], lanes_[k]);
        for (int r = 0; r < evaluations[k]; ++r) count(p[k]);
        heavy = heavy || p[k].vortices > 0;
    }
    const uint32_t min_range = heavy ? min_range_heavy : min_range_light;
    const uint32_t n = s.count;
    // Only [0, mortal) can hold the dead at t1: the census looks there alone.
    const uint32_t mortal = census_bound_ ? mortal_prefix(t0, t1, first) : n;
    census_spared_ += n - mortal;
    // The stages and the update of [b, e), a block at a time.
    auto blocks = [&](uint32_t b, uint32_t e, uint32_t worker) {
        for (uint32_t c = b; c < e; c += pointwise_block) {
            const uint32_t ce = std::min(e, c + pointwise_block);
            integrate(t0, t1, [&](auto &&f) { f(c, ce); }, [&](int k) {
                clear_velocities(p[k].g, c, ce, worker);
                for (int j = 0; j < term_count_; ++j) add_term(terms_[j], p[k], c, ce, worker);
            });
            advance(t0, t1, first, c, ce);
        }
    };
    // A range's births and its census (neither depends on a stage).
    auto births_and_census = [&](uint32_t b, uint32_t e, uint32_t worker) {
        if (e > first) born(std::max(b, first), e);
        if (b < mortal) deaths_[worker].merge(s.census(t1, b, std::min(e, mortal)));
        if (check_bound_ && e > mortal) deaths_[worker].beyond += s.census(t1, std::max(b, mortal), e).count;
    };
    // A light pass is cut into few ranges (a worker's share is one or two),
    // so that the work the newborns add would stay with the worker whose
    // share they are in: each counts as k particles of the split instead, k
    // what the last substeps measured a newborn to cost against one born
    // before (RangeCosts). (A heavy pass's many ranges balance by
    // themselves.) The mortal prefix may be one item of the job, counted as
    // what it cost against as many particles born before: where none of the
    // newborns can die and it is at most one worker's share.
    const uint32_t workers = tasks_->workers(), newborns = n - first;
    const bool weigh = !heavy && workers > 1;
    const bool measure = weigh && pinned_weight_ == 0.0;
    const double wn = pinned_weight_ > 0.0 ? pinned_weight_ : newborn_weight_;
    const double wp = pinned_weight_ > 0.0 ? pinned_weight_ : prefix_weight_;
    uint64_t k = weigh ? static_cast<uint64_t>(std::max(1.0, std::round(wn))) : 1;
    uint64_t lead = std::max<uint64_t>(1, weigh ? static_cast<uint64_t>(std::round(wp * mortal)) : mortal);
    // Many moves: the compaction split between two workers after the job
    // (then the prefix is not an item); with a force, only in a large store.
    const bool split =
        workers > 1 && (split_mode_ == 1 || (split_mode_ == -1 && prefix_mode_ != 1 && last_moves_ >= split_moves &&
                                             (written_ == 0 || n >= split_force_min)));
    const bool prefix_item =
        !split && mortal <= first &&
        (prefix_mode_ == 1 || (prefix_mode_ == -1 && lead * workers <= lead + (first - mortal) + k * newborns));
    // Found too heavy, it is weighed lighter each substep until it is tried
    // again (and measured).
    if (!prefix_item && !split && measure && mortal <= first) prefix_weight_ = 0.75 * prefix_weight_ + 0.25;
    // Items [0, lead) are the prefix (where it is an item), item i >=
    // lead particle at(i).
    const uint32_t start = prefix_item ? mortal : 0, old = first - start;
    if (!prefix_item) lead = 0;
    // Fewer than 2^32 items: the weights made smaller where there would
    // be more (of a store of more than 4 million particles).
    constexpr uint64_t room = UINT32_MAX - 1;
    if (lead + old + k * newborns > room) {
        lead = prefix_item ? std::max<uint32_t>(1, start) : 0;
        k = newborns > 0 ? std::max<uint64_t>(1, std::min(k, (room - lead - old) / newborns)) : 1;
    }
    const auto kk = static_cast<uint32_t>(k), ll = static_cast<uint32_t>(lead);
    auto at = [=](uint32_t i) {
        const uint32_t j = i - ll;
        return j <= old ? start + j : first + (j - old + kk - 1) / kk;
    };
    for (uint32_t w = 0; measure && w < workers; ++w) range_costs_[w] = RangeCosts();
    ParticleStore::Removal removal;
    bool removed = false;
    auto prefix = [&](uint32_t worker) {
        // Its census, the removal's plan and its update; where the
        // survivors move up (the dead among the oldest), every place
        // the compaction reads and writes lies in it, so it runs here,
        // each piece updated just before it moves, while the other
        // workers take the rest.
        removal = s.plan(s.census(t1, 0, mortal));
        if (removal.moves > 0 && removal.up) {
            blocks(removal.hi, mortal, worker);
            s.compact(removal, [&](uint32_t lo, uint32_t hi) { blocks(lo, hi, worker); });
            removed = true;
        } else {
            blocks(0, mortal, worker);
        }
    };
    // The least range in items as many particles' worth as min_range
    // is unweighted: as few ranges as without the weights (with a
    // newborn at 400 items, a pass of 10^4 had been cut into 32 ranges
    // where 4 were meant, each a take of a shared counter and two reads
    // of the clock).
    const uint32_t items = ll + old + kk * newborns;
    const auto least = static_cast<uint32_t>(
        std::max<uint64_t>(min_range, uint64_t{min_range} * items / std::max<uint32_t>(n, 1)));
    tasks_->parallel_for(items, least, [&](uint32_t ib, uint32_t ie, uint32_t worker) {
        if (ib < ll) {  // the range that starts the prefix's items runs it
            if (ib == 0) {
                const uint64_t t = measure ? ticks() : 0;
                prefix(worker);
                if (measure) range_costs_[worker].add_prefix(mortal, ticks() - t);
            }
            ib = ll;
            if (ib >= ie) return;
        }
        const uint32_t b = at(ib), e = at(ie);
        if (b >= e) return;
        const uint64_t t = measure ? ticks() : 0;
        births_and_census(b, e, worker);
        blocks(b, e, worker);
        if (measure) range_costs_[worker].add(b, e, first, ticks() - t);
    }, !heavy);
    if (measure) {
        newborn_weight_ = next_newborn_weight(range_costs_, workers, newborn_weight_);
        prefix_weight_ = next_prefix_weight(range_costs_, workers, prefix_weight_);
    }
    if (!prefix_item) {
        for (uint32_t w = 1; w < workers; ++w) deaths_[0].merge(deaths_[w]);
        removal = s.plan(deaths_[0]);
    }
    if (split && removal.moves > 0) {
        ++split_removals_;
        // Item 0's worker took the census of the oldest (the first ranges
        // are its own): birth and lifetime are in its cache.
        tasks_->parallel_for(2, 1, [&](uint32_t b, uint32_t e, uint32_t) {
            for (uint32_t h = b; h < e; ++h) s.compact(removal, h == 0 ? ColumnHalf::rest : ColumnHalf::positions);
        }, true);
    } else if (!removed) {
        s.compact(removal);
    }
    s.removed(removal);
    last_moves_ = removal.moves;
    note_bound_misses();
}

// The workers' costs of a pass, summed.
static Simulation::RangeCosts summed(const Simulation::RangeCosts *costs, uint32_t workers) {
    Simulation::RangeCosts sum;
    for (uint32_t w = 0; w < workers; ++w) {
        const Simulation::RangeCosts &c = costs[w];
        sum.old_alone += c.old_alone; sum.old_alone_ticks += c.old_alone_ticks;
        sum.old_mixed += c.old_mixed; sum.newborns += c.newborns; sum.mixed_ticks += c.mixed_ticks;
        sum.prefix += c.prefix; sum.prefix_ticks += c.prefix_ticks;
    }
    return sum;
}

double Simulation::next_prefix_weight(const RangeCosts *costs, uint32_t workers, double last) {
    const RangeCosts sum = summed(costs, workers);
    if (sum.old_alone == 0 || sum.prefix == 0 || sum.old_alone_ticks == 0) return last;
    const double one = static_cast<double>(sum.old_alone_ticks) / static_cast<double>(sum.old_alone);
    const double each = static_cast<double>(sum.prefix_ticks) / static_cast<double>(sum.prefix);
    return 0.75 * last + 0.25 * std::min(max_weight, std::max(1.0, each / one));
}

void Simulation::note_bound_misses() {
    for (uint32_t w = 0; check_bound_ && w < tasks_->workers(); ++w) bound_misses_ += deaths_[w].beyond;
}

double Simulation::next_newborn_weight(const RangeCosts *costs, uint32_t workers, double last) {
    const RangeCosts sum = summed(costs, workers);
    if (sum.old_alone == 0 || sum.newborns == 0 || sum.old_alone_ticks == 0) return last;
    const double one = static_cast<double>(sum.old_alone_ticks) / static_cast<double>(sum.old_alone);
    const double newborn = (static_cast<double>(sum.mixed_ticks) - one * static_cast<double>(sum.old_mixed)) /
                           static_cast<double>(sum.newborns);
    return 0.75 * last + 0.25 * std::min(max_weight, std::max(1.0, newborn / one));
}

// The update of every particle (update(b, e, worker)) and the removal of
// the dead, in one job: nothing moves when the dead are the oldest. Where
// survivors move (deaths scattered among the oldest), the span that moves is
// updated a piece at a time just before it does, on one worker (the
// compaction is serial), while the others update the rest; when that span is
// more than half the particles, all are updated in parallel first.
template <class Update>
void Simulation::update_and_remove(const ParticleStore::Removal &removal, uint32_t n, uint32_t min_range,
                                   bool light, Update &&update) {
    ParticleStore &s = particles_;
    const uint32_t span = removal.hi - removal.lo;
    if (span == 0 || span > n / 2) {
        tasks_->parallel_for(n, min_range, [&](uint32_t b, uint32_t e, uint32_t w) { update(b, e, w); }, light);
        s.compact(removal);
    } else {
        // Item 0 is the span; item j > 0 the (j - 1)-th particle of the rest.
        const uint32_t rest = removal.up ? removal.hi : 0;
        tasks_->parallel_for(n - span + 1, min_range, [&](uint32_t b, uint32_t e, uint32_t w) {
            if (b == 0) s.compact(removal, [&](uint32_t lo, uint32_t hi) { update(lo, hi, w); });
            b = std::max<uint32_t>(b, 1);
            if (b < e) update(rest + b - 1, rest + e - 1, w);
        }, light);
    }
    s.removed(removal);
}

// The interaction couples the particles: each stage evaluated over all of
// them before the next, then the update with the removal of the dead.
void Simulation::staged_substep(double t0, double t1, uint32_t first) {
    ParticleStore &s = particles_;
    const uint32_t n = s.count;
    tasks_->parallel_for_light(n - first, min_range_births,
                               [&](uint32_t b, uint32_t e, uint32_t) { born(first + b, first + e); });
    const Stage stage[3] = {{s.x.data(), s.y.data(), s.z.data(), 0.0, t0, t1, first, true},
                            {s.sx.data(), s.sy.data(), s.sz.data(), 0.5, t0, t1, first},
                            {s.sx.data(), s.sy.data(), s.sz.data(), 1.0, t0, t1, first}};
    integrate(
        t0, t1,
        [&](auto &&f) {
            tasks_->parallel_for_light(n, min_range_light, [&](uint32_t b, uint32_t e, uint32_t) { f(b, e); });
        },
        [&](int k) { evaluate(stage[k]); });
    for (uint32_t w = 1; w < tasks_->workers(); ++w) deaths_[0].merge(deaths_[w]);
    const ParticleStore::Removal removal = s.plan(deaths_[0]);
    update_and_remove(removal, n, min_range_light, true, [&](uint32_t b, uint32_t e, uint32_t) {
        advance(t0, t1, first, b, e);
    });
}

// One substep over [t0, t1]: the vortex field at t1, the births in it, the
// particles' motion over it, the dead at t1 removed.
void Simulation::substep(double t0, double t1) {
    field_.advance_to(scene_, seed_, t1);
    grid_built_ = false;
    longest_substep_ = std::max(longest_substep_, t1 - t0);
    ParticleStore &s = particles_;
    const uint32_t first = s.count;
    emit(t1);
    for (uint32_t w = 0; w < tasks_->workers(); ++w) {
        deaths_[w] = WorkerDeaths();
        worker_counts_[w] = WorkerCounts();
    }
    if (pointwise_ && !force_staged_) pointwise_substep(t0, t1, first);
    else staged_substep(t0, t1, first);
    for (uint32_t w = 0; w < tasks_->workers(); ++w) {
        counters_.vortex += worker_counts_[w].vortex;
        counters_.drift += worker_counts_[w].drift;
    }
    // A pair of the columns a step back to their storage's start where it
    // can be, and any that must (ParticleStore::front_pairs).
    const unsigned pairs = s.front_pairs(front_pair_free_);
    if (pairs != 0) {
        tasks_->parallel_for_light(s.count, min_range_light,
                                   [&s, pairs](uint32_t b, uint32_t e, uint32_t) { s.move_to_front(pairs, b, e); });
        s.moved_to_front(pairs);
    }
    ++substeps_;
}

}  // namespace flame3d
