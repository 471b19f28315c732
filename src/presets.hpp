// The built-in scenes: every preset is a scene file under scenes/, embedded
// into the library at build time (cmake/embed_scenes.cmake) and loaded by the
// same parser as users' scene files.
#pragma once
#include "scene.hpp"

namespace flame3d {

int preset_count();
// NULL when out of range.
const char *preset_name(int index);
// NULL when no preset has that name.
const Scene *preset_find(const char *name);

// The embedded scene files, in order (generated).
struct PresetText {
    const char *name;
    const char *text;
};
extern const PresetText preset_texts[];
extern const int preset_text_count;

// A ring of n fixed vortices at height y above centre, radius ring, each of
// outer radius R, core r_c and peak speed v, axes tangent to the ring so that
// the flow inside the ring goes up (paper 2.3 (1): the updraft).
void add_updraft_ring(Scene &scene, Vec3 centre, double y, double ring, int n, double R, double rc,
                      double v);

}  // namespace flame3d
