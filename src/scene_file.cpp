#include "scene_file.hpp"

#include <cmath>
#include <cstring>
#include <initializer_list>
#include <optional>

#include <toml++/toml.h>

#include "emitter.hpp"
#include "message.hpp"
#include "presets.hpp"

namespace flame3d {
namespace {

// A failure at a place in the text.
struct SceneError {
    toml::source_position at;
    std::string what;
};

[[noreturn]] void fail(const toml::node &n, const std::string &what) {
    throw SceneError{n.source().begin, what};
}

const char *type_name(const toml::node &n) {
    switch (n.type()) {
    case toml::node_type::table: return "a table";
    case toml::node_type::array: return "an array";
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    default: return "a date or time";
    }
}

// Refuse every key of t that is not in keys.
void only_keys(const toml::table &t, const char *where, std::initializer_list<const char *> keys) {
    for (auto &&[k, v] : t) {
        bool known = false;
        std::string list;
        for (const char *key : keys) {
            known = known || k.str() == key;
            list += std::string(list.empty() ? "" : ", ") + key;
        }
        if (!known)
            throw SceneError{k.source().begin,
                             strf("unknown key '%.60s' in %s; expected one of: %s",
                                  std::string(k.str()).c_str(), where, list.c_str())};
    }
}

double number(const toml::node &n, const char *what) {
    if (auto v = n.value<double>(); v && (n.is_integer() || n.is_floating_point())) {
        if (!std::isfinite(*v)) fail(n, strf("%s must be finite", what));
        return *v;
    }
    fail(n, strf("%s: expected a number, got %s", what, type_name(n)));
}

double number_in(const toml::node &n, const char *what, double lo, double hi) {
    const double v = number(n, what);
    if (v < lo || v > hi) fail(n, strf("%s = %g is out of range; expected [%g, %g]", what, v, lo, hi));
    return v;
}

std::string text(const toml::node &n, const char *what) {
    if (const auto *s = n.as_string()) return s->get();
    fail(n, strf("%s: expected a string, got %s", what, type_name(n)));
}

Vec3 vec3(const toml::node &n, const char *what) {
    const toml::array *a = n.as_array();
    if (!a || a->size() != 3) fail(n, strf("%s: expected an array of 3 numbers", what));
    return {number((*a)[0], what), number((*a)[1], what), number((*a)[2], what)};
}

// A point of the flame's frame: every coordinate within max_position, so
// that particles born there (and moved at the model's bounded speeds) stay
// far inside float's range, which flame_get_particles, the mesh and the
// camera use. fuzz_scene found an emitter at 8.9e58 whose particles came out
// of flame_get_particles infinite.
constexpr double max_position = 1e9;
Vec3 point(const toml::node &n, const char *what) {
    const Vec3 v = vec3(n, what);
    for (const double c : {v.x, v.y, v.z})
        if (!(std::fabs(c) <= max_position))
            fail(n, strf("%s: %g is out of range; expected coordinates within +-%g", what, c,
                         max_position));
    return v;
}

Vec3 unit(const toml::node &n, const char *what) {
    const Vec3 v = vec3(n, what);
    const double l = length(v);
    if (!(l > 0.0) || !std::isfinite(l)) fail(n, strf("%s must be a non-zero vector", what));
    return (1.0 / l) * v;
}

const toml::table &table(const toml::node &n, const char *what) {
    if (const auto *t = n.as_table()) return *t;
    fail(n, strf("%s: expected a table, got %s", what, type_name(n)));
}

// Every [[what]] entry of an array of tables.
template <class F>
void each_table(const toml::node &n, const char *what, F f) {
    const toml::array *a = n.as_array();
    if (!a) fail(n, strf("%s: expected an array of tables ([[%s]]), got %s", what, what, type_name(n)));
    for (const toml::node &e : *a) f(table(e, what));
}

struct EffectName {
    const char *name;
    uint32_t bit;
};
const EffectName effect_names[] = {
    {"random_vortices", FLAME_EFFECT_RANDOM_VORTICES}, {"fixed_vortices", FLAME_EFFECT_FIXED_VORTICES},
    {"interaction", FLAME_EFFECT_INTERACTION},         {"buoyancy", FLAME_EFFECT_BUOYANCY},
    {"wind", FLAME_EFFECT_WIND},                       {"vortex_drift", FLAME_EFFECT_VORTEX_DRIFT},
    {"temperature_fade", FLAME_EFFECT_TEMPERATURE_FADE},
};

uint32_t effects(const toml::node &n) {
    const toml::array *a = n.as_array();
    if (!a) fail(n, "effects: expected an array of effect names");
    uint32_t mask = 0;
    for (const toml::node &e : *a) {
        const std::string s = text(e, "effects");
        uint32_t bit = 0;
        std::string list;
        for (const EffectName &en : effect_names) {
            if (s == en.name) bit = en.bit;
            list += std::string(list.empty() ? "" : ", ") + en.name;
        }
        if (!bit) fail(e, strf("unknown effect '%.60s'; expected one of: %s", s.c_str(), list.c_str()));
        mask |= bit;
    }
    return mask;
}

// [params]: every key a parameter's stable name; dotted keys and nested
// tables are the same thing ("emit.rate" = 1, emit.rate = 1, [params.emit]).
void params(const toml::table &t, const std::string &prefix, Params &p, bool &curve_set) {
    for (auto &&[k, v] : t) {
        const std::string name = prefix + std::string(k.str());
        if (const toml::table *sub = v.as_table()) {
            params(*sub, name + ".", p, curve_set);
            continue;
        }
        const int id = param_find(name.c_str());
        if (id < 0)
            throw SceneError{k.source().begin,
                             strf("unknown parameter '%.80s'; expected a name of flame_param_info "
                                  "(e.g. emit.rate, buoyancy.k)", name.c_str())};
        const double value = number(v, name.c_str());
        const std::string bad = param_check_value(id, value);
        if (!bad.empty()) fail(v, bad);
        p.v[id] = value;
        curve_set = curve_set || id == FLAME_PARAM_TEMPERATURE_CURVE;
    }
}

EmitterShape shape(const toml::node &n) {
    const std::string s = text(n, "shape");
    if (s == "grid") return EmitterShape::grid;
    if (s == "point") return EmitterShape::point;
    if (s == "disk") return EmitterShape::disk;
    if (s == "line") return EmitterShape::line;
    if (s == "box") return EmitterShape::box;
    fail(n, strf("unknown shape '%.40s'; expected one of: grid, point, disk, line, box", s.c_str()));
}

// base = "preset": start from a preset (parsed from its own file).
void base(const toml::node &n, Scene &s, const std::vector<Scene> *bases) {
    const std::string name = text(n, "base");
    const Scene *p = nullptr;
    std::string list;
    if (bases) {
        for (const Scene &b : *bases) {
            if (name == b.name.c_str()) p = &b;
            list += std::string(list.empty() ? "" : ", ") + b.name.c_str();
        }
    } else {
        p = preset_find(name.c_str());
        for (int i = 0; i < preset_count(); ++i) list += std::string(i ? ", " : "") + preset_name(i);
    }
    if (!p) fail(n, strf("base: no preset named '%.60s'; expected one of: %s", name.c_str(), list.c_str()));
    s = *p;
}

void parse_into(const toml::table &root, Scene &s, const std::vector<Scene> *bases) {
    only_keys(root, "the scene", {"base", "name", "effects", "length_scale", "params", "emitters",
                                  "vortex_region", "fixed_vortices", "updraft_rings", "color_ramp",
                                  "camera"});
    if (const toml::node *n = root.get("base")) base(*n, s, bases);
    if (const toml::node *n = root.get("name")) s.name = text(*n, "name").c_str();
    bool curve_set = false;
    if (const toml::node *n = root.get("params"))
        params(table(*n, "params"), "", s.params, curve_set);
    if (const toml::node *n = root.get("effects")) {
        const uint32_t mask = effects(*n);
        // The fade effect is temperature.curve = 1: they must agree.
        const bool fade = (mask & FLAME_EFFECT_TEMPERATURE_FADE) != 0;
        if (curve_set && (s.params[FLAME_PARAM_TEMPERATURE_CURVE] == 1.0) != fade)
            fail(*n, "effects and params.temperature.curve disagree: temperature_fade is "
                     "temperature.curve = 1; give one of them");
        s.params[FLAME_PARAM_TEMPERATURE_CURVE] = fade ? 1.0 : 0.0;
        s.effects = mask;
    } else if (curve_set) {
        s.effects = (s.effects & ~uint32_t{FLAME_EFFECT_TEMPERATURE_FADE}) |
                    (s.params[FLAME_PARAM_TEMPERATURE_CURVE] == 1.0 ? uint32_t{FLAME_EFFECT_TEMPERATURE_FADE} : 0u);
    }
    if (const toml::node *n = root.get("length_scale"))
        s.length_scale = number_in(*n, "length_scale", 1e-6, 1e6);
    if (const toml::node *n = root.get("emitters")) {
        Vector<EmitterSpec> list;
        each_table(*n, "emitters", [&](const toml::table &t) {
            const bool first = list.empty();
            if (first)
                only_keys(t, "the first [[emitters]] (its size, rate, grid and jitter are the "
                             "emit.* parameters)", {"shape", "position"});
            else
                only_keys(t, "[[emitters]]", {"shape", "position", "size", "rate", "grid", "jitter"});
            EmitterSpec e;
            if (const toml::node *v = t.get("shape")) e.shape = shape(*v);
            if (const toml::node *v = t.get("position")) e.centre = point(*v, "position");
            if (!first) {
                const Params d;
                e.size = d[FLAME_PARAM_EMIT_SIZE];
                e.rate = d[FLAME_PARAM_EMIT_RATE];
                e.grid = d[FLAME_PARAM_EMIT_GRID];
                e.jitter = d[FLAME_PARAM_EMIT_JITTER];
                auto get = [&](const char *key, int id, double &out) {
                    if (const toml::node *v = t.get(key)) {
                        out = number(*v, key);
                        const std::string bad = param_check_value(id, out);
                        if (!bad.empty()) fail(*v, strf("%s (as emit.%s)", bad.c_str(), key));
                    }
                };
                get("size", FLAME_PARAM_EMIT_SIZE, e.size);
                get("rate", FLAME_PARAM_EMIT_RATE, e.rate);
                get("grid", FLAME_PARAM_EMIT_GRID, e.grid);
                get("jitter", FLAME_PARAM_EMIT_JITTER, e.jitter);
            }
            if (list.size() == max_emitters) fail(t, strf("more than %u emitters", max_emitters));
            list.push_back(e);
        });
        if (list.empty()) fail(*n, "emitters: expected at least one [[emitters]] table");
        s.emitters = list;
    }
    if (const toml::node *n = root.get("vortex_region")) {
        const toml::table &t = table(*n, "vortex_region");
        only_keys(t, "[vortex_region]", {"min", "max", "axes"});
        if (const toml::node *v = t.get("min")) s.vortex_region.lo = point(*v, "min");
        if (const toml::node *v = t.get("max")) s.vortex_region.hi = point(*v, "max");
        const Box &b = s.vortex_region;
        if (!(b.lo.x <= b.hi.x && b.lo.y <= b.hi.y && b.lo.z <= b.hi.z))
            fail(*n, "vortex_region: expected min <= max on every axis");
        if (const toml::node *v = t.get("axes")) {
            const std::string a = text(*v, "axes");
            if (a == "sphere") s.vortex_axes = AxisMode::sphere;
            else if (a == "horizontal") s.vortex_axes = AxisMode::horizontal;
            else if (a == "view") s.vortex_axes = AxisMode::view;
            else fail(*v, strf("unknown axes '%.40s'; expected one of: sphere, horizontal, view", a.c_str()));
        }
    }
    const double max_len = 1e4;
    if (const toml::node *n = root.get("fixed_vortices")) {
        each_table(*n, "fixed_vortices", [&](const toml::table &t) {
            only_keys(t, "[[fixed_vortices]]", {"centre", "axis", "radius", "core", "speed"});
            for (const char *key : {"centre", "axis", "radius", "core", "speed"})
                if (!t.get(key)) fail(t, strf("[[fixed_vortices]]: missing key '%s'", key));
            FixedVortex v;
            v.centre = point(*t.get("centre"), "centre");
            v.axis = unit(*t.get("axis"), "axis");
            v.radius = number_in(*t.get("radius"), "radius", 1e-6, max_len);
            v.core = number_in(*t.get("core"), "core", 1e-9, max_len);
            if (!(v.core < v.radius)) fail(*t.get("core"), "core: expected 0 < core < radius");
            v.speed = number_in(*t.get("speed"), "speed", -1e4, 1e4);
            s.fixed.push_back(v);
        });
    }
    if (const toml::node *n = root.get("updraft_rings")) {
        each_table(*n, "updraft_rings", [&](const toml::table &t) {
            only_keys(t, "[[updraft_rings]]",
                      {"height", "radius", "count", "vortex_radius", "core", "speed", "centre"});
            for (const char *key : {"height", "radius", "count", "vortex_radius", "core", "speed"})
                if (!t.get(key)) fail(t, strf("[[updraft_rings]]: missing key '%s'", key));
            const double count = number_in(*t.get("count"), "count", 1, 256);
            if (count != std::floor(count)) fail(*t.get("count"), "count: expected an integer");
            const double R = number_in(*t.get("vortex_radius"), "vortex_radius", 1e-6, max_len);
            const double rc = number_in(*t.get("core"), "core", 1e-9, max_len);
            if (!(rc < R)) fail(*t.get("core"), "core: expected 0 < core < vortex_radius");
            Vec3 c;
            if (const toml::node *v = t.get("centre")) c = point(*v, "centre");
            add_updraft_ring(s, c, number_in(*t.get("height"), "height", -max_position, max_position),
                             number_in(*t.get("radius"), "radius", 0, max_len),
                             static_cast<int>(count), R, rc, number_in(*t.get("speed"), "speed", -1e4, 1e4));
        });
    }
    if (const toml::node *n = root.get("color_ramp")) {
        ColorRamp ramp;
        ramp.count = 0;
        each_table(*n, "color_ramp", [&](const toml::table &t) {
            only_keys(t, "[[color_ramp]]", {"at", "rgb"});
            if (!t.get("at") || !t.get("rgb")) fail(t, "[[color_ramp]]: expected keys 'at' and 'rgb'");
            if (ramp.count == ColorRamp::max_stops)
                fail(t, strf("color_ramp: more than %d stops", ColorRamp::max_stops));
            ColorRamp::Stop &st = ramp.stops[ramp.count];
            st.t = number_in(*t.get("at"), "at", 0.0, 1.0);
            if (ramp.count > 0 && st.t < ramp.stops[ramp.count - 1].t)
                fail(*t.get("at"), "at: expected the stops in ascending order");
            const Vec3 c = vec3(*t.get("rgb"), "rgb");
            if (c.x < 0 || c.y < 0 || c.z < 0) fail(*t.get("rgb"), "rgb: expected values >= 0");
            st.rgb[0] = c.x; st.rgb[1] = c.y; st.rgb[2] = c.z;
            ++ramp.count;
        });
        if (ramp.count == 0) fail(*n, "color_ramp: expected at least one [[color_ramp]] stop");
        s.ramp = ramp;
    }
    if (const toml::node *n = root.get("camera")) {
        const toml::table &t = table(*n, "camera");
        only_keys(t, "[camera]", {"eye", "target", "up", "fov_y", "near", "far"});
        CameraSpec &c = s.camera;
        if (const toml::node *v = t.get("eye")) c.eye = point(*v, "eye");
        if (const toml::node *v = t.get("target")) c.target = point(*v, "target");
        if (const toml::node *v = t.get("up")) c.up = vec3(*v, "up");
        if (const toml::node *v = t.get("fov_y")) c.fov_y_degrees = number_in(*v, "fov_y", 1e-3, 179.0);
        if (const toml::node *v = t.get("near")) c.z_near = number_in(*v, "near", 1e-6, 1e6);
        if (const toml::node *v = t.get("far")) c.z_far = number_in(*v, "far", 1e-6, 1e9);
        if (!(c.z_near < c.z_far)) fail(*n, "camera: expected near < far");
    }
    const std::string order = param_check_order(s.params);
    if (!order.empty()) {
        const toml::node *p = root.get("params");
        throw SceneError{p ? p->source().begin : root.source().begin, order};
    }
}

}  // namespace

bool parse_scene(std::string_view text, Scene &out, std::string &error,
                 const std::vector<Scene> *bases) {
    // Scene text is ASCII: toml++ 3.3 (Debian 12) reaches
    // __builtin_unreachable(), undefined behaviour, for many non-ASCII code
    // points where it looks for whitespace (fuzz/corpus/fuzz_scene/toml-*).
    unsigned line = 1, column = 1;
    for (const char ch : text) {
        const auto b = static_cast<unsigned char>(ch);
        if (b >= 0x80 || (b < 0x20 && b != '\n' && b != '\r' && b != '\t')) {
            error = strf("line %u, column %u: byte 0x%02x; expected ASCII text (tabs and line "
                         "breaks allowed): scene files are plain ASCII",
                         line, column, static_cast<unsigned>(b));
            return false;
        }
        if (b == '\n') { ++line; column = 1; } else { ++column; }
    }
    try {
        toml::table root = toml::parse(text);
        Scene s;
        parse_into(root, s, bases);
        out = s;
        return true;
    } catch (const toml::parse_error &e) {
        error = strf("line %u, column %u: %.*s", static_cast<unsigned>(e.source().begin.line),
                     static_cast<unsigned>(e.source().begin.column),
                     static_cast<int>(e.description().size()), e.description().data());
    } catch (const SceneError &e) {
        error = strf("line %u, column %u: %s", static_cast<unsigned>(e.at.line),
                     static_cast<unsigned>(e.at.column), e.what.c_str());
    }
    return false;
}

}  // namespace flame3d
