#include "simulation.hpp"

#include <algorithm>
#include <cmath>

#include "buoyancy.hpp"
#include "interaction.hpp"

namespace flame3d {

Simulation::Simulation(const Scene &scene, uint64_t seed, uint32_t capacity)
    : scene_(scene), seed_(seed) {
    particles_.reserve(capacity);
    const auto max_vortices = static_cast<size_t>(param_info(FLAME_PARAM_VORTEX_COUNT).max_value);
    states_.reserve(max_vortices + scene_.fixed.size());
    reset();
}

void Simulation::reset() {
    time_ = 0.0;
    substeps_ = emitted_ = dropped_ = 0;
    particles_.count = 0;
    field_.reset(scene_, seed_, 0.0);
    states_.resize(field_.size());
    emitter_.reset(0.0, scene_.params[FLAME_PARAM_EMIT_RATE]);
}

void Simulation::set_param(int id, double value) {
    if (id == FLAME_PARAM_VORTEX_COUNT) {
        // The one change that allocates: done first, so that if it throws the
        // value is not stored either (std::vector::resize is all or nothing;
        // states_ has room for the maximum since construction).
        field_.resize(scene_, seed_, time_, static_cast<uint32_t>(value));
        states_.resize(field_.size());
    } else if (id == FLAME_PARAM_EMIT_RATE) {
        emitter_.set_rate(time_, value);
    }
    scene_.params.v[id] = value;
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
    hash(scene_.params.v, sizeof scene_.params.v);
    emitter_.hash_into(hash);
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
// its exact time (MODEL.md section 1).
void Simulation::emit(double t1) {
    const uint64_t n = emitter_.count_before(t1);
    if (n == 0) return;
    const uint64_t first = emitter_.next();
    // Births that are sure to be dead at t1 (older than the longest possible
    // lifetime) are emitted and gone: count them without storing them.
    const Params &p = scene_.params;
    const double T_longest =
        p[FLAME_PARAM_PARTICLE_LIFETIME] * (1.0 + 0.5 * p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER]);
    uint64_t lo = 0, hi = n;
    while (lo < hi) {
        const uint64_t mid = lo + (hi - lo) / 2;
        if (t1 - emitter_.birth_time(first + mid) > T_longest) lo = mid + 1; else hi = mid;
    }
    const uint64_t dead = lo;
    const uint64_t live = n - dead;
    const uint64_t room = particles_.capacity - particles_.count;
    const uint64_t stored = std::min(live, room);
    ParticleStore &s = particles_;
    for (uint64_t j = 0; j < stored; ++j) {
        const uint64_t k = first + dead + j;
        const uint32_t i = s.count++;
        const Emitter::Birth b = Emitter::birth(scene_, seed_, k);
        s.x[i] = b.position.x; s.y[i] = b.position.y; s.z[i] = b.position.z;
        s.birth[i] = emitter_.birth_time(k);
        s.lifetime[i] = b.lifetime;
        s.id[i] = k;
    }
    emitted_ += n;
    dropped_ += live - stored;
    emitter_.consume(n);
}

// F_s: particles already alive feel the field at t0; a newborn (from
// first_newborn on) feels it at its own birth time.
void Simulation::add_vortex_velocity(double t0, uint32_t first_newborn) {
    ParticleStore &s = particles_;
    const uint32_t nv = field_.size();
    if (nv == 0) return;
    VortexState *st = states_.data();
    field_.states_at(t0, st);
    for (uint32_t i = 0; i < first_newborn; ++i) {
        const Vec3 w = field_velocity(st, nv, {s.x[i], s.y[i], s.z[i]});
        s.vx[i] += w.x; s.vy[i] += w.y; s.vz[i] += w.z;
    }
    for (uint32_t i = first_newborn; i < s.count; ++i) {
        field_.states_at(s.birth[i], st);
        const Vec3 w = field_velocity(st, nv, {s.x[i], s.y[i], s.z[i]});
        s.vx[i] += w.x; s.vy[i] += w.y; s.vz[i] += w.z;
    }
}

// One explicit Euler step of the paper over [t0, t1]: dP/dt = F(P, t), the
// force acting as a velocity (MODEL.md section 3, "Motion"). Each particle's
// update starts at max(t0, its birth): t0 for those alive before the substep
// (all born before t0), the birth time for the newborns.
void Simulation::substep(double t0, double t1) {
    field_.advance_to(scene_, seed_, t1);
    ParticleStore &s = particles_;
    const uint32_t first_newborn = s.count;
    emit(t1);
    const uint32_t n = s.count;
    std::fill_n(s.vx.data(), n, 0.0);
    std::fill_n(s.vy.data(), n, 0.0);
    std::fill_n(s.vz.data(), n, 0.0);

    const Params &p = scene_.params;
    add_vortex_velocity(t0, first_newborn);

    // F_a = k_a e(t) U.
    const int curve = static_cast<int>(p[FLAME_PARAM_TEMPERATURE_CURVE]);
    const double e_max = p[FLAME_PARAM_TEMPERATURE_MAX], k_a = p[FLAME_PARAM_BUOYANCY_K];
    for (uint32_t i = 0; i < n; ++i)
        s.vy[i] += buoyancy_velocity(
            k_a, temperature(curve, e_max, std::max(t0, s.birth[i]) - s.birth[i], s.lifetime[i]));

    // F_r, the exact all-pairs sum.
    const double k_r = p[FLAME_PARAM_INTERACTION_K];
    if (k_r != 0.0)
        add_interaction_exact(s.x.data(), s.y.data(), s.z.data(), n, k_r,
                              coincidence_distance(), s.vx.data(), s.vy.data(), s.vz.data());

    for (uint32_t i = 0; i < n; ++i) {
        const double h = t1 - std::max(t0, s.birth[i]);
        s.x[i] += s.vx[i] * h;
        s.y[i] += s.vy[i] * h;
        s.z[i] += s.vz[i] * h;
    }
    s.remove_dead(t1);
    ++substeps_;
}

}  // namespace flame3d
