// Parallel work inside one step or render (DESIGN.md, "Threads"): a
// parallel-for over items [0, count), run through the host's task callbacks
// (Box2D v3's enqueue/finish) or the small built-in pool. Every caller makes
// each item's result independent of which worker runs it and of how the items
// are split into ranges, so results are bit for bit the same for any thread
// count; per-worker scratch is indexed by the worker number (< workers()).
#pragma once
#include <cstdint>
#include <memory>
#include <type_traits>
#include <utility>

#include "flame3d.h"

namespace flame3d {

using RangeFn = void (*)(uint32_t begin, uint32_t end, uint32_t worker, void *context);

class TaskSystem {
public:
    static constexpr uint32_t max_workers = 64;
    // When every thread of the built-in pool sleeps, a light job of fewer
    // items than this many min_ranges runs on the caller alone.
    static constexpr uint32_t asleep_least_ranges = 16;

    TaskSystem();  // one worker: everything runs on the calling thread
    ~TaskSystem();
    TaskSystem(const TaskSystem &) = delete;
    TaskSystem &operator=(const TaskSystem &) = delete;

    // The built-in pool with `threads` workers (1 .. max_workers), the
    // calling thread being worker 0. Starts threads: throws std::bad_alloc or
    // std::system_error, and then leaves the previous setting.
    void use_pool(uint32_t threads);
    // The host's callbacks, with workers (1 .. max_workers) worker numbers.
    void use_host(uint32_t workers, flame_enqueue_task_fn *enqueue, flame_finish_task_fn *finish,
                  void *user);
    uint32_t workers() const { return workers_; }
    // How long the built-in pool's threads wait for the next job spinning
    // before they sleep, in seconds (0 .. max_spin; default_spin until set):
    // kept across use_pool and use_host, used by the pool's threads.
    static constexpr double default_spin = 360e-6, max_spin = 1.0;
    void set_spin(double seconds);
    double spin() const { return spin_; }
    // Whether the built-in pool's threads all sleep (the next job that wants
    // them wakes them, and they help late): false for one worker or a host.
    bool asleep() const;
    bool host() const { return enqueue_ != nullptr; }

    // fn(begin, end, worker, context) over ranges covering [0, count) once,
    // each of at least min_range items (but the last), of about equal size
    // and, when few and min_range > 1, a multiple of the workers in number;
    // returns when all ran. One range on the calling thread when that is all
    // there is room for (count < 2 min_range), there is one worker, or the
    // built-in pool's threads all sleep and the job is light and small (but
    // for a burst of such jobs back to back for over 2 ms, which wakes them).
    // light: a range of min_range items is a few microseconds of work at most
    // (a light pass over particles), so that fewer than asleep_least_ranges of
    // them take less than waking a sleeping thread. A thread still waking up
    // when the others have taken every range is not waited for.
    // Allocates nothing. Not reentrant: fn must not call run() (no part of
    // the library nests them), and fn must not throw.
    void run(RangeFn fn, void *context, uint32_t count, uint32_t min_range, bool light = false) const;

    // The size of the ranges the built-in pool cuts count items into for
    // `workers` workers (the last range shorter): count for one range.
    static uint32_t chunk_size(uint32_t count, uint32_t min_range, uint32_t workers);

    template <class F>
    void parallel_for(uint32_t count, uint32_t min_range, F &&f, bool light = false) const {
        using Fn = std::remove_reference_t<F>;
        run([](uint32_t b, uint32_t e, uint32_t w, void *c) { (*static_cast<Fn *>(c))(b, e, w); },
            const_cast<void *>(static_cast<const void *>(&f)), count, min_range, light);
    }
    // A light job (run()).
    template <class F>
    void parallel_for_light(uint32_t count, uint32_t min_range, F &&f) const {
        parallel_for(count, min_range, std::forward<F>(f), true);
    }

    // A one-worker system for code that has none of its own (tests).
    static const TaskSystem &serial();

private:
    struct Pool;
    struct PoolDelete {  // made and freed in the flame's memory (memory.hpp)
        void operator()(Pool *p) const noexcept;
    };
    uint32_t workers_ = 1;
    double spin_ = default_spin;
    std::unique_ptr<Pool, PoolDelete> pool_;
    flame_enqueue_task_fn *enqueue_ = nullptr;
    flame_finish_task_fn *finish_ = nullptr;
    void *user_ = nullptr;
};

}  // namespace flame3d
