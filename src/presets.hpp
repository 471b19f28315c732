// The built-in scenes (paper 4): "candle" (Fig. 14) and "bonfire" (Fig. 13).
#pragma once
#include "scene.hpp"

namespace flame3d {

int preset_count();
// NULL when out of range.
const char *preset_name(int index);
// NULL when no preset has that name.
const Scene *preset_find(const char *name);

// A ring of n fixed vortices at height y, radius ring, each of outer radius R,
// core r_c and peak speed v, axes tangent to the ring so that the flow inside
// the ring goes up (paper 2.3 (1): the updraft).
void add_updraft_ring(Scene &scene, double y, double ring, int n, double R, double rc, double v);

}  // namespace flame3d
