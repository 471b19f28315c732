// The tunable parameters: stable ids and names, bounds, defaults (flame3d.h).
#pragma once
#include <cstdint>
#include <string>

#include "flame3d.h"

namespace flame3d {

constexpr int param_count = FLAME_PARAM_RENDER_SAMPLES + 1;

struct ParamInfo {
    const char *name;
    double min_value;
    double max_value;
    double default_value;  // the candle preset's value
    bool integer;
};

// The table entry of a parameter id; id must be in [0, param_count).
const ParamInfo &param_info(int id);
// Id of a name, or -1.
int param_find(const char *name);

// Current values of every parameter, indexed by flame_param.
struct Params {
    double v[param_count];
    Params();  // the defaults
    double operator[](flame_param p) const { return v[p]; }
    double &operator[](flame_param p) { return v[p]; }
};

// Check that value may be stored in parameter id given the other values of p
// (bounds, integrality and min <= max pairs). Returns "" when it may, else the
// message for the caller.
std::string param_check(const Params &p, int id, double value);
// The same without the pairs: bounds and integrality alone.
std::string param_check_value(int id, double value);
// The min <= max pairs of a whole set of values: "" or the first violated.
std::string param_check_order(const Params &p);

}  // namespace flame3d
