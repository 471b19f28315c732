// Scene files: TOML text -> a validated Scene (docs/scenes.md). The presets
// are scene files too, embedded at build time and read by the same parser.
#pragma once
#include <string>
#include <string_view>
#include <vector>

#include "scene.hpp"

namespace flame3d {

// Parse text into out. On failure returns false, leaves out alone and sets
// error to "line L, column C: what was wrong; what was expected".
// A scene's `base` names a preset; the presets themselves are parsed with
// bases = the presets before them.
bool parse_scene(std::string_view text, Scene &out, std::string &error,
                 const std::vector<Scene> *bases = nullptr);

}  // namespace flame3d
