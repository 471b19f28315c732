// What the benchmarks time with: a monotonic clock in ms, and the median of
// repetitions (the figure every table quotes).
#pragma once
#include <algorithm>
#include <chrono>
#include <vector>

namespace bench {

inline double now_ms() {
    using namespace std::chrono;
    return duration<double, std::milli>(steady_clock::now().time_since_epoch()).count();
}

inline double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace bench
