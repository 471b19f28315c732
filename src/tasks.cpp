#include "tasks.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

namespace flame3d {

// The built-in pool: workers 1 .. n-1 are threads that sleep on a condition
// variable between jobs; the caller is worker 0. A job is a range count cut
// into chunks that every worker takes from one atomic counter. The caller
// returns only when every thread has left the job, so the next job never
// meets a thread still reading the last one.
struct TaskSystem::Pool {
    std::vector<std::thread> threads;
    std::mutex mutex;
    std::condition_variable wake, done;
    uint64_t generation = 0;
    uint32_t left = 0;  // threads still in the current job
    bool stop = false;
    // The current job, written under the mutex before generation moves.
    RangeFn fn = nullptr;
    void *context = nullptr;
    uint32_t count = 0, chunk = 1, chunks = 0;
    std::atomic<uint32_t> next{0};

    void work(uint32_t worker) {
        for (uint32_t c; (c = next.fetch_add(1, std::memory_order_relaxed)) < chunks;) {
            const uint32_t b = c * chunk;
            fn(b, std::min(count, b + chunk), worker, context);
        }
    }

    void loop(uint32_t worker) {
        uint64_t seen = 0;
        for (;;) {
            {
                std::unique_lock<std::mutex> lock(mutex);
                wake.wait(lock, [&] { return stop || generation != seen; });
                if (stop) return;
                seen = generation;
            }
            work(worker);
            std::lock_guard<std::mutex> lock(mutex);
            if (--left == 0) done.notify_one();
        }
    }

    ~Pool() {
        {
            std::lock_guard<std::mutex> lock(mutex);
            stop = true;
        }
        wake.notify_all();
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
    Pool &p = *pool_;
    // A few chunks a worker evens out uneven items without much overhead.
    const uint32_t target = workers_ * 4;
    const uint32_t chunk = std::max(min_range, (count + target - 1) / target);
    {
        std::lock_guard<std::mutex> lock(p.mutex);
        p.fn = fn;
        p.context = context;
        p.count = count;
        p.chunk = chunk;
        p.chunks = (count + chunk - 1) / chunk;
        p.next.store(0, std::memory_order_relaxed);
        p.left = static_cast<uint32_t>(p.threads.size());
        ++p.generation;
    }
    p.wake.notify_all();
    p.work(0);
    std::unique_lock<std::mutex> lock(p.mutex);
    p.done.wait(lock, [&] { return p.left == 0; });
}

}  // namespace flame3d
