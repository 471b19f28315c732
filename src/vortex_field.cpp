#include "vortex_field.hpp"

#include <algorithm>

#include "random.hpp"

namespace flame3d {
namespace {

Vec3 draw_axis(AxisMode mode, double u1, double u2) {
    const double phi = 2.0 * M_PI * u2;
    switch (mode) {
    case AxisMode::horizontal:
        return {std::cos(phi), 0.0, std::sin(phi)};
    case AxisMode::view:
        return {0.0, 0.0, u1 < 0.5 ? -1.0 : 1.0};
    case AxisMode::sphere:
    default: {
        // Uniform on the sphere (Archimedes): height uniform in [-1, 1].
        const double y = 2.0 * u1 - 1.0;
        const double s = std::sqrt(std::max(0.0, 1.0 - y * y));
        return {s * std::cos(phi), y, s * std::sin(phi)};
    }
    }
}

uint64_t vortex_key(uint32_t j, uint32_t r) { return (static_cast<uint64_t>(j) << 32) | r; }

}  // namespace

Vortex VortexField::draw_generation(const Scene &scene, uint64_t seed, uint32_t j, uint32_t r,
                                    double birth) {
    const Params &p = scene.params;
    const Box &box = scene.vortex_region;
    const Draws a = draw(seed, DrawKind::vortex, vortex_key(j, r), 0);
    const Draws b = draw(seed, DrawKind::vortex, vortex_key(j, r), 1);
    Vortex v;
    v.centre = {lerp(box.lo.x, box.hi.x, a.u[0]), lerp(box.lo.y, box.hi.y, a.u[1]),
                lerp(box.lo.z, box.hi.z, a.u[2])};
    v.radius0 = lerp(p[FLAME_PARAM_VORTEX_RADIUS_MIN], p[FLAME_PARAM_VORTEX_RADIUS_MAX], a.u[3]);
    v.core = p[FLAME_PARAM_VORTEX_CORE_RATIO] * v.radius0;
    v.speed0 = lerp(p[FLAME_PARAM_VORTEX_SPEED_MIN], p[FLAME_PARAM_VORTEX_SPEED_MAX], b.u[0]);
    v.axis = draw_axis(scene.vortex_axes, b.u[1], b.u[2]);
    v.lifetime =
        lerp(p[FLAME_PARAM_VORTEX_LIFETIME_MIN], p[FLAME_PARAM_VORTEX_LIFETIME_MAX], b.u[3]);
    v.birth = birth;
    if (r == 0) {
        // The first generation is already part-way through its life at t0.
        const Draws c = draw(seed, DrawKind::vortex, vortex_key(j, r), 2);
        v.birth = birth - c.u[0] * v.lifetime;
    }
    return v;
}

void VortexField::reset(const Scene &scene, uint64_t seed, double t0) {
    fixed_.clear();
    for (const FixedVortex &f : scene.fixed)
        fixed_.push_back({f.centre, f.axis, f.radius, f.core, f.speed, 0.0, INFINITY});
    slots_.clear();
    resize(scene, seed, t0, static_cast<uint32_t>(scene.params[FLAME_PARAM_VORTEX_COUNT]));
}

void VortexField::resize(const Scene &scene, uint64_t seed, double t, uint32_t count) {
    const uint32_t old = static_cast<uint32_t>(slots_.size());
    slots_.resize(count);
    for (uint32_t j = old; j < count; ++j) {
        const Vortex v = draw_generation(scene, seed, j, 0, t);
        slots_[j] = {v, v, 0};
    }
}

void VortexField::advance_to(const Scene &scene, uint64_t seed, double t) {
    for (uint32_t j = 0; j < slots_.size(); ++j) {
        Slot &s = slots_[j];
        bool reborn = false;
        while (t >= s.current.birth + s.current.lifetime) {
            // "Reborn at once with fresh draws": the next generation starts
            // exactly when this one ends.
            const double end = s.current.birth + s.current.lifetime;
            if (!reborn) s.previous = s.current;
            reborn = true;
            s.current = draw_generation(scene, seed, j, ++s.rebirth, end);
        }
    }
}

namespace {

// The box of generation v's spheres over [a, b] within its life: the radius
// grows, so R(b) bounds it; the drift moves the centre along y.
void add_generation_box(const Vortex &v, double a, double b, const VortexField::Selection &sel,
                        Box &box, bool &any) {
    a = std::max(a, v.birth);
    b = std::min(b, v.birth + v.lifetime);
    if (!(a <= b)) return;
    const double r = v.radius0 * (1.0 + (b - v.birth) / v.lifetime);
    double y0 = v.centre.y, y1 = v.centre.y;
    if (sel.drift) {
        const double ya = v.centre.y + sel.drift_speed * (a - v.birth);
        const double yb = v.centre.y + sel.drift_speed * (b - v.birth);
        y0 = std::min(ya, yb);
        y1 = std::max(ya, yb);
    }
    const Box g{{v.centre.x - r, y0 - r, v.centre.z - r}, {v.centre.x + r, y1 + r, v.centre.z + r}};
    if (!any) {
        box = g;
        any = true;
        return;
    }
    box.lo = {std::min(box.lo.x, g.lo.x), std::min(box.lo.y, g.lo.y), std::min(box.lo.z, g.lo.z)};
    box.hi = {std::max(box.hi.x, g.hi.x), std::max(box.hi.y, g.hi.y), std::max(box.hi.z, g.hi.z)};
}

}  // namespace

uint32_t VortexField::bounds_over(double t0, double t1, const Selection &sel, Box *out) const {
    uint32_t n = 0;
    if (sel.fixed)
        for (const Vortex &v : fixed_)
            out[n++] = {{v.centre.x - v.radius0, v.centre.y - v.radius0, v.centre.z - v.radius0},
                        {v.centre.x + v.radius0, v.centre.y + v.radius0, v.centre.z + v.radius0}};
    if (sel.random)
        for (const Slot &s : slots_) {
            Box box{s.current.centre, s.current.centre};  // a point: moves nothing
            bool any = false;
            add_generation_box(s.current, t0, t1, sel, box, any);
            if (s.current.birth > t0) add_generation_box(s.previous, t0, t1, sel, box, any);
            out[n++] = box;
        }
    return n;
}

uint32_t VortexField::states_at(double t, const Selection &sel, VortexState *out) const {
    const uint32_t n = (sel.fixed ? static_cast<uint32_t>(fixed_.size()) : 0) +
                       (sel.random ? static_cast<uint32_t>(slots_.size()) : 0);
    for (uint32_t i = 0; i < n; ++i) out[i] = state_at(i, t, sel);
    return n;
}

}  // namespace flame3d
