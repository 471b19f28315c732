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

EmitterSpec Emitter::spec(const Scene &scene, uint32_t e) {
    EmitterSpec s = scene.emitters[e];
    if (e == 0) {
        const Params &p = scene.params;
        s.size = p[FLAME_PARAM_EMIT_SIZE];
        s.rate = p[FLAME_PARAM_EMIT_RATE];
        s.grid = p[FLAME_PARAM_EMIT_GRID];
        s.jitter = p[FLAME_PARAM_EMIT_JITTER];
    }
    return s;
}

namespace {

// Offset of cell i of n, jittered by u in [0, 1), on a segment of length size
// centred on 0.
double cell(double i, double n, double jitter, double u, double size) {
    return ((i + 0.5 + jitter * (u - 0.5)) / n - 0.5) * size;
}

}  // namespace

Emitter::Birth Emitter::birth(const Scene &scene, const EmitterSpec &spec, uint64_t seed,
                              uint64_t id, uint64_t k) {
    const Params &p = scene.params;
    const Draws d = draw(seed, DrawKind::particle, id, 0);
    const uint64_t n = static_cast<uint64_t>(spec.grid);
    const double nd = static_cast<double>(n), size = spec.size;
    Vec3 off;
    switch (spec.shape) {
    case EmitterShape::grid: {
        const uint64_t g = k % (n * n);
        off = {cell(static_cast<double>(g % n), nd, spec.jitter, d.u[0], size), 0.0,
               cell(static_cast<double>(g / n), nd, spec.jitter, d.u[1], size)};
        break;
    }
    case EmitterShape::point:
        break;
    case EmitterShape::disk: {
        // Uniform in area: the radius goes as the square root.
        const double r = 0.5 * size * std::sqrt(d.u[0]), a = 2.0 * M_PI * d.u[1];
        off = {r * std::cos(a), 0.0, r * std::sin(a)};
        break;
    }
    case EmitterShape::line:
        off = {cell(static_cast<double>(k % n), nd, spec.jitter, d.u[0], size), 0.0, 0.0};
        break;
    case EmitterShape::box:
        off = {(d.u[0] - 0.5) * size, (d.u[1] - 0.5) * size, (d.u[3] - 0.5) * size};
        break;
    }
    Birth b;
    b.position = spec.centre + off;
    b.lifetime = p[FLAME_PARAM_PARTICLE_LIFETIME] *
                 (1.0 + p[FLAME_PARAM_PARTICLE_LIFETIME_JITTER] * (d.u[2] - 0.5));
    return b;
}

}  // namespace flame3d
