#include "tasks.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

namespace flame3d {

// The built-in pool: workers 1 .. n-1 are threads that wait between jobs;
// the caller is worker 0. A job is a range count cut into chunks that every
// worker takes from one atomic counter. The caller returns only when every
// thread has left the job, so the next job never meets a thread still
// reading the last one. Waiting spins a little before it sleeps on a
// condition variable: a step is a dozen jobs in a row, and a futex wake-up
// costs tens of microseconds each time (the spin is what OpenMP runtimes do).
struct TaskSystem::Pool {
    static constexpr int spins = 20000;  // pause instructions: about 360 us on this project's machine

    std::vector<std::thread> threads;
    std::mutex mutex;
    std::condition_variable wake, done;
    std::atomic<uint64_t> generation{0};
    std::atomic<uint32_t> left{0};  // threads still in the current job
    uint32_t sleepers = 0;          // threads asleep on wake (under mutex)
    bool caller_asleep = false;     // the caller asleep on done (under mutex)
    std::atomic<bool> stop{false};
    // The current job, written before generation moves (release).
    RangeFn fn = nullptr;
    void *context = nullptr;
    uint32_t count = 0, chunk = 1, chunks = 0;
    std::atomic<uint32_t> next{0};

    static void pause() {
#if defined(__x86_64__) || defined(__i386__)
        __builtin_ia32_pause();
#endif
    }

    void work(uint32_t worker) {
        for (uint32_t c; (c = next.fetch_add(1, std::memory_order_relaxed)) < chunks;) {
            const uint32_t b = c * chunk;
            fn(b, std::min(count, b + chunk), worker, context);
        }
    }

    void loop(uint32_t worker) {
        uint64_t seen = 0;
        for (;;) {
            auto moved = [&] {
                return stop.load(std::memory_order_acquire) ||
                       generation.load(std::memory_order_acquire) != seen;
            };
            for (int i = 0; i < spins && !moved(); ++i) pause();
            if (!moved()) {
                std::unique_lock<std::mutex> lock(mutex);
                ++sleepers;
                wake.wait(lock, moved);
                --sleepers;
            }
            if (stop.load(std::memory_order_acquire)) return;
            seen = generation.load(std::memory_order_acquire);
            work(worker);
            if (left.fetch_sub(1, std::memory_order_acq_rel) == 1) {
                std::lock_guard<std::mutex> lock(mutex);
                if (caller_asleep) done.notify_one();
            }
        }
    }

    void run(RangeFn f, void *ctx, uint32_t n, uint32_t size) {
        fn = f;
        context = ctx;
        count = n;
        chunk = size;
        chunks = (n + size - 1) / size;
        next.store(0, std::memory_order_relaxed);
        left.store(static_cast<uint32_t>(threads.size()), std::memory_order_relaxed);
        {
            std::lock_guard<std::mutex> lock(mutex);
            generation.fetch_add(1, std::memory_order_release);
            if (sleepers > 0) wake.notify_all();
        }
        work(0);
        auto finished = [&] { return left.load(std::memory_order_acquire) == 0; };
        for (int i = 0; i < spins && !finished(); ++i) pause();
        if (!finished()) {
            std::unique_lock<std::mutex> lock(mutex);
            caller_asleep = true;
            done.wait(lock, finished);
            caller_asleep = false;
        }
    }

    ~Pool() {
        {
            std::lock_guard<std::mutex> lock(mutex);
            stop.store(true, std::memory_order_release);
            wake.notify_all();
        }
        for (std::thread &t : threads) t.join();
    }
};

TaskSystem::TaskSystem() = default;
TaskSystem::~TaskSystem() = default;

const TaskSystem &TaskSystem::serial() {
    static const TaskSystem one;
    return one;
}

void TaskSystem::use_pool(uint32_t threads) {
    std::unique_ptr<Pool> pool;
    if (threads > 1) {
        pool = std::make_unique<Pool>();
        pool->threads.reserve(threads - 1);
        // A failed start destroys the pool, which stops the threads started.
        for (uint32_t w = 1; w < threads; ++w)
            pool->threads.emplace_back([p = pool.get(), w] { p->loop(w); });
    }
    pool_ = std::move(pool);
    workers_ = threads;
    enqueue_ = nullptr;
    finish_ = nullptr;
    user_ = nullptr;
}

void TaskSystem::use_host(uint32_t workers, flame_enqueue_task_fn *enqueue,
                          flame_finish_task_fn *finish, void *user) {
    pool_.reset();
    workers_ = workers;
    enqueue_ = enqueue;
    finish_ = finish;
    user_ = user;
}

void TaskSystem::run(RangeFn fn, void *context, uint32_t count, uint32_t min_range) const {
    if (count == 0) return;
    min_range = std::max<uint32_t>(min_range, 1);
    if (workers_ == 1 || count <= min_range) {
        fn(0, count, 0, context);
        return;
    }
    if (enqueue_) {
        void *task = enqueue_(fn, count, min_range, context, user_);
        if (task) finish_(task, user_);
        return;
    }
    // Chunks enough that a worker slower than the others (uneven items, or
    // this machine's two virtual CPUs, which differ in vector speed by up to
    // a half for minutes) leaves little behind it: Barnes-Hut at 10^6 on two
    // threads (build + forces, 6 runs interleaved) 260-314 ms at 4 chunks a
    // worker, 267-282 at 16. Each chunk costs one atomic increment; min_range
    // keeps cheap items together.
    const uint32_t target = workers_ * 16;
    pool_->run(fn, context, count, std::max(min_range, (count + target - 1) / target));
}

}  // namespace flame3d
