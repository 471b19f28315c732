#include "tasks.hpp"

#include "memory.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <vector>

namespace flame3d {

// The built-in pool: workers 1 .. n-1 are threads that wait between jobs;
// the caller is worker 0. A job is a range count cut into chunks; worker w
// owns the w-th of n contiguous blocks of them and takes its own from the
// front, then, when it has none left, takes the others' from their back. So
// on CPUs of one speed each worker meets the same particles in every pass of
// a step (the update reads the velocities where the same worker wrote them,
// in its own cache: from one shared counter half of them came from the other
// core's), and a slower or a late worker is still relieved of its last
// chunks. The caller returns only when every
// thread that entered the job has left it, so the next job never meets a
// thread still reading the last one; a thread that has not entered by the
// time the caller has run out of chunks is shut out of it (the job is
// closed), so a thread still waking up never holds the caller back: the job
// ran on those that were there. Waiting spins a while before it sleeps on a
// condition variable (TaskSystem::set_spin: 360 us unless set, a clock read
// every 64 pauses): a step is a dozen jobs in a row, each of which would
// otherwise pay a futex wake-up (the spin is what OpenMP runtimes do, and
// what their KMP_BLOCKTIME / GOMP_SPINCOUNT set). On
// this project's machine (a virtual one) the notify itself costs the caller
// about 6 us and the thread runs 3 us later (bench_scaling --paced, after 5
// ms idle), but a thread woken after the machine has idled helps late: with
// jobs that waited for every thread, a step of 10^4 particles a frame apart
// took about 1.9 ms on two threads against 0.023 on one (docs/performance.md,
// "A frame apart"). So a job is asked of sleeping threads once (until one
// wakes, later jobs do not ask again), is not waited for by them, and a
// small one is not asked of them at all (TaskSystem::run). A host that
// steps once a frame and can spare the cores may set the spin above its
// frame: then the threads never sleep between frames (bench_scaling --paced).
struct TaskSystem::Pool {
    // The caller's wait for the threads in a job to leave it, in pause
    // instructions: about 360 us on this project's machine.
    static constexpr int spins = 20000;
    std::atomic<int64_t> spin_ns{static_cast<int64_t>(default_spin * 1e9)};  // the threads' wait for a job

    Vector<std::thread> threads;
    std::mutex mutex;
    std::condition_variable wake, done;
    // The current job, written before its generation is published in
    // state, state itself and the first two workers' chunks (below): one
    // cache line, which a job of two workers moves between the cores fewest
    // times (an empty job of two workers took 0.6 us, 1.0 us with these on
    // three lines). state is the job's generation (high 32 bits), whether it
    // is closed (bit 31) and how many threads are in it (the low bits): a
    // thread enters with a compare-and-swap on the generation it saw while
    // the job is open, so it never enters a later job by mistake.
    struct alignas(64) Job {
        std::atomic<uint64_t> state{0};
        RangeFn fn = nullptr;
        void *context = nullptr;
        uint32_t count = 0, chunk = 1;
        std::atomic<uint64_t> range[2] = {};
    } job;
    static constexpr uint64_t closed = uint64_t{1} << 31, inside = closed - 1;
    static uint32_t generation(uint64_t state) { return static_cast<uint32_t>(state >> 32); }
    // Threads asleep on wake, and whether the caller is asleep on done: set
    // under the mutex before the sleeper's last look at its condition, read
    // without it after the change that ends the wait (both sequentially
    // consistent, so that a wake-up is never lost and the mutex is taken only
    // when someone sleeps: it was taken twice a job, each time a cache line
    // from the other core).
    std::atomic<uint32_t> sleepers{0};
    std::atomic<bool> caller_asleep{false};
    std::atomic<bool> waking{false};  // notified, not yet awake: no need to notify again
    std::atomic<bool> stop{false};
    // Worker w's chunks not yet taken: [low, high) as low | high << 32; a
    // cache line each from the third worker on.
    struct alignas(64) Owned {
        std::atomic<uint64_t> range{0};
    };
    Owned more[max_workers - 2];
    std::atomic<uint64_t> &owned(uint32_t w) { return w < 2 ? job.range[w] : more[w - 2].range; }

    static void pause() {
#if defined(__x86_64__) || defined(__i386__)
        __builtin_ia32_pause();
#endif
    }

    static uint64_t pack(uint32_t low, uint32_t high) { return low | uint64_t{high} << 32; }
    // A chunk of worker w's, from the front (its own) or the back (a thief);
    // false when it has none left.
    bool take(uint32_t w, bool front, uint32_t &c) {
        std::atomic<uint64_t> &r = owned(w);
        uint64_t v = r.load(std::memory_order_relaxed);
        for (;;) {
            const auto low = static_cast<uint32_t>(v), high = static_cast<uint32_t>(v >> 32);
            if (low >= high) return false;
            const uint64_t next = front ? pack(low + 1, high) : pack(low, high - 1);
            if (r.compare_exchange_weak(v, next, std::memory_order_relaxed)) {
                c = front ? low : high - 1;
                return true;
            }
        }
    }
    void run_chunk(uint32_t c, uint32_t worker) {
        const uint32_t b = c * job.chunk;
        job.fn(b, std::min(job.count, b + job.chunk), worker, job.context);
    }
    void work(uint32_t worker) {
        const auto n = static_cast<uint32_t>(threads.size() + 1);
        uint32_t c;
        while (take(worker, true, c)) run_chunk(c, worker);
        for (uint32_t k = 1; k < n; ++k) {
            const uint32_t victim = (worker + k) % n;
            while (take(victim, false, c)) run_chunk(c, worker);
        }
    }

    // Spin until ready() or for spin_ns, the clock read every 64 pauses.
    template <class Ready>
    void wait_spinning(Ready &&ready) const {
        using clock = std::chrono::steady_clock;
        const std::chrono::nanoseconds limit(spin_ns.load(std::memory_order_relaxed));
        if (limit.count() <= 0 || ready()) return;
        const clock::time_point start = clock::now();
        for (uint32_t i = 1; !ready(); ++i) {
            pause();
            if ((i & 63u) == 0 && clock::now() - start >= limit) return;
        }
    }

    void loop(uint32_t worker) {
        uint32_t seen = 0;
        for (;;) {
            auto moved = [&] { return stop.load() || generation(job.state.load()) != seen; };
            wait_spinning(moved);
            if (!moved()) {
                std::unique_lock<std::mutex> lock(mutex);
                sleepers.fetch_add(1);
                wake.wait(lock, moved);
                sleepers.fetch_sub(1);
                waking.store(false);
            }
            if (stop.load()) return;
            uint64_t st = job.state.load(std::memory_order_acquire);
            seen = generation(st);
            // Enter while the job is open (a closed one ran without us).
            while (!(st & closed) && generation(st) == seen &&
                   !job.state.compare_exchange_weak(st, st + 1, std::memory_order_acquire)) {}
            if ((st & closed) || generation(st) != seen) continue;
            work(worker);
            const uint64_t before = job.state.fetch_sub(1, std::memory_order_release);
            if ((before & inside) == 1 && (before & closed) && caller_asleep.load()) {
                std::lock_guard<std::mutex> lock(mutex);
                done.notify_one();
            }
        }
    }

    // Every thread asleep (none has looked for work for a while).
    bool asleep() const { return sleepers.load() == threads.size(); }

    // Light jobs that run on the caller while the threads sleep (TaskSystem::
    // run) and come back to back for long, with no pause longer than
    // burst_gap between them, are a burst of work (a tool stepping a small
    // flame in a loop, not a game stepping it once a frame): after burst_wake
    // of one, the threads are woken after all. Only the caller touches these.
    static constexpr double burst_gap = 1.0, burst_wake = 2.0;  // ms
    double burst_start = 0.0, last_alone = -1e300;
    static double now_ms() {
        using namespace std::chrono;
        return duration<double, std::milli>(steady_clock::now().time_since_epoch()).count();
    }
    // Whether the next light job, the threads asleep, runs on the caller
    // alone (true), noting when; false when a burst has lasted long enough.
    bool alone_again() {
        const double t = now_ms();
        if (t - last_alone > burst_gap) burst_start = t;
        last_alone = t;
        return t - burst_start < burst_wake;
    }

    void run(RangeFn f, void *ctx, uint32_t n, uint32_t size) {
        job.fn = f;
        job.context = ctx;
        job.count = n;
        job.chunk = size;
        const uint64_t chunks = (n + size - 1) / size;
        const auto workers = static_cast<uint32_t>(threads.size() + 1);
        for (uint32_t w = 0; w < workers; ++w)
            owned(w).store(pack(static_cast<uint32_t>(chunks * w / workers),
                                static_cast<uint32_t>(chunks * (w + 1) / workers)),
                           std::memory_order_relaxed);
        const uint32_t next = generation(job.state.load(std::memory_order_relaxed)) + 1;
        job.state.store(uint64_t{next} << 32);  // open, nobody inside
        if (sleepers.load() > 0 && !waking.load()) {
            std::lock_guard<std::mutex> lock(mutex);
            if (sleepers.load() > 0) {
                waking.store(true);
                wake.notify_all();
            }
        }
        work(0);
        // Every chunk is taken: those inside finish theirs, no one else enters.
        job.state.fetch_or(closed);
        auto finished = [&] { return (job.state.load() & inside) == 0; };
        for (int i = 0; i < spins && !finished(); ++i) pause();
        if (!finished()) {
            std::unique_lock<std::mutex> lock(mutex);
            caller_asleep.store(true);
            done.wait(lock, finished);
            caller_asleep.store(false);
        }
    }

    ~Pool() {
        {
            std::lock_guard<std::mutex> lock(mutex);
            stop.store(true);
            wake.notify_all();
        }
        for (std::thread &t : threads) t.join();
    }
};

void TaskSystem::PoolDelete::operator()(Pool *p) const noexcept { delete_object(p); }

bool TaskSystem::asleep() const { return pool_ && pool_->asleep(); }

void TaskSystem::set_spin(double seconds) {
    spin_ = seconds;
    if (pool_) pool_->spin_ns.store(static_cast<int64_t>(seconds * 1e9));
}

TaskSystem::TaskSystem() = default;
TaskSystem::~TaskSystem() = default;

const TaskSystem &TaskSystem::serial() {
    static const TaskSystem one;
    return one;
}

void TaskSystem::use_pool(uint32_t threads) {
    std::unique_ptr<Pool, PoolDelete> pool;
    if (threads > 1) {
        pool.reset(new_object<Pool>());
        pool->spin_ns.store(static_cast<int64_t>(spin_ * 1e9));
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

void TaskSystem::run(RangeFn fn, void *context, uint32_t count, uint32_t min_range, bool light) const {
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
    const uint32_t size = chunk_size(count, min_range, workers_);
    if (size >= count) {
        fn(0, count, 0, context);
        return;
    }
    // A light job of a few least ranges is shorter than waking threads that
    // sleep (above): the caller runs it alone, unless such jobs have come
    // back to back for a while (Pool::alone_again). (The exact interaction's
    // least range is 0.1 ms, Barnes-Hut's tens of microseconds: those always
    // wake them.)
    if (light && count < uint64_t{asleep_least_ranges} * min_range && pool_->asleep() &&
        pool_->alone_again()) {
        fn(0, count, 0, context);
        return;
    }
    pool_->run(fn, context, count, size);
}

uint32_t TaskSystem::chunk_size(uint32_t count, uint32_t min_range, uint32_t workers) {
    min_range = std::max<uint32_t>(min_range, 1);
    if (workers <= 1 || count <= min_range) return count;
    // Chunks enough that a worker slower than the others (uneven items, or
    // this machine's two virtual CPUs, which differ in vector speed by up to
    // a half for minutes) leaves little behind it: Barnes-Hut at 10^6 on two
    // threads (build + forces, 6 runs interleaved) 260-314 ms at 4 chunks a
    // worker, 267-282 at 16. Each chunk costs one compare-and-swap; min_range
    // keeps cheap items together. The chunks are of about equal size, and
    // when there are few of cheap items (min_range > 1), a multiple of the
    // workers in number: 10,000 light items at 8,192 a chunk ran as 8,192 +
    // 1,808, so that a second worker saved a fifth of the time instead of a
    // half. Items of min_range 1 may each be large (the render's bins, the
    // largest first): a chunk each, however few (5 bins in chunks of 2 left
    // the largest two to one worker, and a render on two threads took as
    // long as on one).
    const uint32_t target = workers * 16;
    const uint32_t size = std::max(min_range, (count + target - 1) / target);
    uint32_t chunks = std::max<uint32_t>(1, count / size);
    if (min_range > 1 && chunks < target && chunks >= workers) chunks -= chunks % workers;
    return chunks == 1 ? count : (count + chunks - 1) / chunks;
}

}  // namespace flame3d
