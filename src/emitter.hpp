// The emitter (paper 2.2 (1), 2.3 (2), Fig. 9): an N x N grid of points on a
// horizontal square, emitting at a constant rate. Particle k is born at an
// exact time and starts at grid point k mod N^2, jittered inside its cell.
#pragma once
#include <cstdint>

#include "scene.hpp"
#include "vec3.hpp"

namespace flame3d {

class Emitter {
public:
    // No births yet; the first is at time t0 when the rate is positive.
    void reset(double t0, double rate);
    // A new rate from time t on: the next particle is born at t.
    void set_rate(double t, double rate);

    // Birth time of particle k >= next(): exact, independent of the substeps.
    double birth_time(uint64_t k) const {
        return epoch_time_ + static_cast<double>(k - epoch_index_) / rate_;
    }
    // Number of particles, from next() on, born before time t.
    uint64_t count_before(double t) const;
    uint64_t next() const { return next_; }
    void consume(uint64_t n) { next_ += n; }
    // Feed the emitter's state to hash(const void *, size_t).
    template <class Hash>
    void hash_into(Hash &hash) const {
        hash(&next_, sizeof next_);
        hash(&epoch_index_, sizeof epoch_index_);
        hash(&epoch_time_, sizeof epoch_time_);
        hash(&rate_, sizeof rate_);
    }

    // What particle k is born with, from its one block of draws: where it
    // starts (paper Fig. 9), in the flame's frame, and its lifetime (T_p,
    // randomised by particle.lifetime_jitter).
    struct Birth {
        Vec3 position;
        double lifetime;
    };
    static Birth birth(const Scene &scene, uint64_t seed, uint64_t k);

private:
    uint64_t next_ = 0;         // the next particle to be born
    uint64_t epoch_index_ = 0;  // particle born at epoch_time_
    double epoch_time_ = 0.0;
    double rate_ = 0.0;
};

}  // namespace flame3d
