#include "presets.hpp"

#include "memory.hpp"

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "scene_file.hpp"

namespace flame3d {

void add_updraft_ring(Scene &scene, Vec3 centre, double y, double ring, int n, double R, double rc,
                      double v) {
    for (int i = 0; i < n; ++i) {
        const double phi = 2.0 * M_PI * i / n;
        const double c = std::cos(phi), s = std::sin(phi);
        // With centre (ring c, y, ring s), the axis (s, 0, -c) turns the flow
        // at the ring's centre to +y: a x r = (s,0,-c) x (-ring c, 0, -ring s).
        scene.fixed.push_back(
            {{centre.x + ring * c, centre.y + y, centre.z + ring * s}, {s, 0.0, -c}, R, rc, v});
    }
}

namespace {

// Parsed once, in order: a preset may take an earlier one as its base. In
// the C++ runtime's memory, whatever flame's call first asks for them: they
// outlive every flame.
const std::vector<Scene> &all() {
    static const std::vector<Scene> presets = [] {
        MemoryScope runtime(nullptr);
        std::vector<Scene> list;
        for (int i = 0; i < preset_text_count; ++i) {
            Scene s;
            std::string error;
            if (!parse_scene(preset_texts[i].text, s, error, &list))
                throw std::logic_error(std::string("built-in scene ") + preset_texts[i].name +
                                       ".toml: " + error);
            s.name = preset_texts[i].name;
            list.push_back(s);
        }
        return list;
    }();
    return presets;
}

}  // namespace

int preset_count() { return preset_text_count; }

const char *preset_name(int index) {
    if (index < 0 || index >= preset_text_count) return nullptr;
    return preset_texts[index].name;
}

const Scene *preset_find(const char *name) {
    for (const Scene &s : all())
        if (s.name == name) return &s;
    return nullptr;
}

}  // namespace flame3d
