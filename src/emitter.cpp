#include "emitter.hpp"

#include <cmath>

#include "random.hpp"

namespace flame3d {

void Emitter::reset(double t0, double rate) {
    next_ = 0;
    set_rate(t0, rate);
}

void Emitter::set_rate(double t, double rate) {
    epoch_index_ = next_;
    epoch_time_ = t;
    rate_ = rate;
}

uint64_t Emitter::count_before(double t) const {
    if (!(rate_ > 0.0) || t <= epoch_time_) return 0;
    // Estimate from the closed form, then settle it against birth_time itself
    // so that the count agrees bit for bit with the times births get.
    const double span = (t - epoch_time_) * rate_;
    if (span >= 0x1p62) return UINT64_MAX / 4;  // far beyond any capacity
    uint64_t end = epoch_index_ + static_cast<uint64_t>(std::ceil(span));
    while (end > next_ && birth_time(end - 1) >= t) --end;
    while (birth_time(end) < t) ++end;
    return end > next_ ? end - next_ : 0;
}

Emitter::Birth Emitter::birth(const Scene &scene, uint64_t seed, uint64_t k) {
    const Params &p = scene.params;
    const uint64_t n = static_cast<uint64_t>(p[FLAME_PARAM_EMIT_GRID]);
    const uint64_t g = k % (n * n);
    const double i = static_cast<double>(g % n), j = static_cast<double>(g / n);
    const double size = p[FLAME_PARAM_EMIT_SIZE], jitter = p[FLAME_PARAM_EMIT_JITTER];
    const double nd = static_cast<double>(n);
    const Draws d = draw(seed, DrawKind::particle, k, 0);
    const Vec3 c = scene.emitter_centre;
    Birth b;
    b.position = {c.x + ((i + 0.5 + jitter * (d.u[0] - 0.5)) / nd - 0.5) * size, c.y,
                  c.z + ((j + 0.5 + jitter * (d.u[1] - 0.5)) / nd - 0.5) * size};
    b.lifetime = p[FLAME_PARAM_PARTICLE_LIFETIME] *
                 (1.0 + p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] * (d.u[2] - 0.5));
    return b;
}

}  // namespace flame3d
