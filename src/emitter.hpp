// The emitters (paper 2.2 (1), 2.3 (2), Fig. 9). Each emits at a constant
// rate; its particle k is born at an exact time. Emitter 0 is the paper's
// N x N grid by default and takes its size, rate, grid and jitter from the
// emit.* parameters; a scene may add emitters of other shapes (the logs of a
// bonfire, a line of fire).
#pragma once
#include <cstdint>

#include "scene.hpp"
#include "vec3.hpp"

namespace flame3d {

constexpr uint32_t max_emitters = 256;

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

    // Emitter e of the scene, with emitter 0's numbers from the parameters.
    static EmitterSpec spec(const Scene &scene, uint32_t e);
    // The identity of particle k of emitter e: its draws are keyed by it.
    static uint64_t particle_id(uint32_t e, uint64_t k) { return (uint64_t{e} << 48) | k; }

    // What a particle is born with, from its one block of draws: where it
    // starts, in the flame's frame, and its lifetime (T_p, randomised by
    // particle.lifetime_jitter).
    struct Birth {
        Vec3 position;
        double lifetime;
    };
    static Birth birth(const Scene &scene, const EmitterSpec &spec, uint64_t seed, uint64_t id,
                       uint64_t k);

    // Particles k0 .. k0 + n - 1 of this emitter, number e: element j of
    // each array gets what particle_id(e, k0 + j), birth() and birth_time()
    // give, bit for bit. A grid's births go eight at a time where the CPU
    // has AVX-512 (the draws' rounds and the cells' arithmetic in vectors:
    // a birth one at a time cost about 17 ns); others one at a time.
    struct Births {
        double *x, *y, *z, *birth, *lifetime;
        uint64_t *id;
    };
    void births(const Scene &scene, const EmitterSpec &spec, uint64_t seed, uint32_t e,
                uint64_t k0, uint32_t n, const Births &out) const;
    // Whether births() takes the vector path on this CPU (for its test).
    static bool vector_births();

private:
    uint64_t next_ = 0;         // the next particle to be born
    uint64_t epoch_index_ = 0;  // particle born at epoch_time_
    double epoch_time_ = 0.0;
    double rate_ = 0.0;
};

}  // namespace flame3d
