// The task system (src/tasks.hpp): the pool really runs ranges at once on
// distinct workers, every item exactly once in ranges of at least min_range,
// and one worker (or a count within min_range) runs inline on the caller.
// The other thread tests compare results only, which a pool that ran
// everything on the caller would pass too. A pool whose threads all sleep
// runs a small light job on the caller, wakes them for a burst of those or
// for a larger job, and never waits for a thread still waking. Inside a task
// nothing asserts (cmocka's failure would jump on another thread): what a
// task finds wrong is counted and asserted after.
#include <algorithm>
#include <atomic>
#include <mutex>
#include <utility>
#include <chrono>
#include <thread>
#include <vector>

extern "C" {
#include "check.h"
}
#include "tasks.hpp"

using namespace flame3d;

namespace {

// Every worker of a pool of n holds a range at the same time: each range
// waits until all n worker numbers have been seen (or 10 s pass, which a
// working pool never needs).
void all_workers_at_once(const TaskSystem &tasks) {
    const uint32_t n = tasks.workers();
    std::atomic<uint32_t> seen{0};
    std::atomic<int> bad{0};
    const uint32_t all = (1u << n) - 1;
    tasks.parallel_for(8 * n, 1, [&](uint32_t, uint32_t, uint32_t worker) {
        if (worker >= n) {
            bad.fetch_add(1);
            return;
        }
        seen.fetch_or(1u << worker);
        const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
        while (seen.load() != all && std::chrono::steady_clock::now() < deadline)
            std::this_thread::yield();
    });
    assert_int_equal(bad.load(), 0);
    assert_int_equal(seen.load(), all);
}

void expect_all_workers_at_once(uint32_t n) {
    TaskSystem tasks;
    tasks.use_pool(n);
    assert_int_equal(tasks.workers(), n);
    all_workers_at_once(tasks);
}

void test_pool_runs_workers_at_once(void **) {
    expect_all_workers_at_once(2);
    expect_all_workers_at_once(3);
}

// Long enough for the pool's threads to have stopped spinning (20,000 pauses,
// under a millisecond natively, some tens under valgrind) and to sleep.
void let_pool_sleep() { std::this_thread::sleep_for(std::chrono::milliseconds(300)); }

void test_every_item_once(void **) {
    TaskSystem tasks;
    tasks.use_pool(3);
    for (uint32_t count : {1u, 7u, 100u, 4097u, 100000u}) {
        for (uint32_t min_range : {1u, 64u, 5000u}) {
            std::vector<std::atomic<int>> hits(count);
            std::atomic<int> short_ranges{0}, bad{0};
            tasks.parallel_for(count, min_range, [&](uint32_t b, uint32_t e, uint32_t) {
                if (!(b < e && e <= count)) {
                    bad.fetch_add(1);
                    return;
                }
                if (e - b < min_range && e != count) short_ranges.fetch_add(1);
                for (uint32_t i = b; i < e; ++i) hits[i].fetch_add(1);
            });
            assert_int_equal(bad.load(), 0);
            for (uint32_t i = 0; i < count; ++i) assert_int_equal(hits[i].load(), 1);
            assert_int_equal(short_ranges.load(), 0);
        }
    }
}

// Each call records whether it was one range [0, count) on worker 0 on the
// calling thread.
struct Inline {
    std::thread::id caller = std::this_thread::get_id();
    std::atomic<int> calls{0}, off{0};
    void operator()(uint32_t b, uint32_t e, uint32_t w, uint32_t count) {
        calls.fetch_add(1);
        if (b != 0 || e != count || w != 0 || std::this_thread::get_id() != caller) off.fetch_add(1);
    }
};

void test_one_worker_inline(void **) {
    Inline one;
    TaskSystem::serial().parallel_for(1000, 1, [&](uint32_t b, uint32_t e, uint32_t w) { one(b, e, w, 1000); });
    assert_int_equal(one.calls.load(), 1);
    assert_int_equal(one.off.load(), 0);
    // Within min_range: inline too, even with a pool; nothing for 0 items.
    TaskSystem tasks;
    tasks.use_pool(2);
    Inline small;
    tasks.parallel_for(100, 100, [&](uint32_t b, uint32_t e, uint32_t w) { small(b, e, w, 100); });
    tasks.parallel_for(0, 1, [&](uint32_t b, uint32_t e, uint32_t w) { small(b, e, w, 0); });
    assert_int_equal(small.calls.load(), 1);
    assert_int_equal(small.off.load(), 0);
    // Room for one range of min_range only: inline as well.
    Inline under_two;
    tasks.parallel_for(199, 100, [&](uint32_t b, uint32_t e, uint32_t w) { under_two(b, e, w, 199); });
    assert_int_equal(under_two.calls.load(), 1);
    assert_int_equal(under_two.off.load(), 0);
}

// Ranges are of one size but the last (a few items shorter), at least
// min_range, and when few, a multiple of the workers in number: 10,000 items
// at 2,048 run as 4 x 2,500 on two workers, 3 x 3,334 on three (the pool cut
// 8,192 + 1,808 for 10,000 at 8,192 before: a second worker saved a fifth).
// The pool's jobs take exactly those ranges (asleep or not: these jobs are
// not light ones).
void test_even_ranges(void **) {
    for (uint32_t threads : {2u, 3u}) {
        TaskSystem tasks;
        tasks.use_pool(threads);
        for (uint32_t count : {5000u, 7000u, 10000u, 100000u, 1000000u}) {
            const uint32_t min_range = 2048;
            const uint32_t size = TaskSystem::chunk_size(count, min_range, threads);
            const uint32_t k = (count + size - 1) / size, last = count - (k - 1) * size;
            assert_true(size >= min_range);
            assert_true(last <= size && last + k > size);
            // As many as there is room for, down to a multiple of the workers.
            if (count / min_range < threads) assert_int_equal(k, count / min_range);
            else assert_true(k % threads == 0 || k == 16 * threads);
            std::mutex m;
            std::vector<std::pair<uint32_t, uint32_t>> ranges;
            tasks.parallel_for(count, min_range, [&](uint32_t b, uint32_t e, uint32_t) {
                std::lock_guard<std::mutex> lock(m);
                ranges.push_back({b, e});
            });
            std::sort(ranges.begin(), ranges.end());
            assert_int_equal(ranges.size(), k);
            for (uint32_t r = 0; r < k; ++r) {
                assert_int_equal(ranges[r].first, r * size);
                assert_int_equal(ranges[r].second, std::min(count, (r + 1) * size));
            }
        }
    }
    // One range: one worker, or no room for two.
    assert_int_equal(TaskSystem::chunk_size(10000, 2048, 1), 10000);
    assert_int_equal(TaskSystem::chunk_size(4000, 2048, 2), 4000);
}

// Every thread asleep: a light job of fewer than asleep_least_ranges least
// ranges runs as one range on the caller; a larger one, or one not light
// (ranges that may each be long), wakes the threads and they take part.
void test_asleep_small_job_inline(void **) {
    TaskSystem tasks;
    tasks.use_pool(2);
    const uint32_t min_range = 2048, small = TaskSystem::asleep_least_ranges * min_range - 1;
    let_pool_sleep();
    Inline one;
    tasks.parallel_for_light(small, min_range, [&](uint32_t b, uint32_t e, uint32_t w) { one(b, e, w, small); });
    assert_int_equal(one.calls.load(), 1);
    assert_int_equal(one.off.load(), 0);
    let_pool_sleep();
    all_workers_at_once(tasks);  // not light: both workers, however few the items
    // A larger job wakes them: within a few tries (each after a sleep) the
    // other worker takes a range of it (it may arrive after the caller has
    // taken them all, and then is not waited for).
    bool other = false;
    for (int tries = 0; tries < 20 && !other; ++tries) {
        let_pool_sleep();
        std::atomic<uint32_t> workers{0};
        std::vector<std::atomic<int>> hits(1u << 20);
        tasks.parallel_for_light(1u << 20, min_range, [&](uint32_t b, uint32_t e, uint32_t w) {
            workers.fetch_or(1u << w);
            for (uint32_t i = b; i < e; ++i) hits[i].fetch_add(1);
            // Long enough ranges for a waking thread to find some left.
            const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(200);
            while (std::chrono::steady_clock::now() < until) {}
        });
        for (uint32_t i = 0; i < hits.size(); ++i) assert_int_equal(hits[i].load(), 1);
        other = (workers.load() & 2) != 0;
    }
    assert_true(other);
}

// The threads' spin (TaskSystem::set_spin): spinning for a second, they are
// awake 100 ms after a job, and a small light job then takes both workers;
// set to none, they sleep straight after their next job (well within the
// second they would have spun); kept across use_pool.
void test_spin(void **) {
    TaskSystem tasks;
    assert_true(tasks.spin() == TaskSystem::default_spin);
    tasks.set_spin(1.0);
    tasks.use_pool(2);
    assert_true(tasks.spin() == 1.0);
    all_workers_at_once(tasks);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    assert_false(tasks.asleep());
    // Awake: a light job of a few ranges is theirs too (no rule keeps it on
    // the caller), within some tries (the other worker may find every range
    // taken, or not run at all for a while on a loaded machine: each job it
    // sees starts its second of spinning again).
    bool other = false;
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(3);
    while (!other && std::chrono::steady_clock::now() < give_up) {
        std::atomic<uint32_t> workers{0};
        tasks.parallel_for_light(4 * 2048, 2048, [&](uint32_t, uint32_t, uint32_t w) {
            workers.fetch_or(1u << w);
            const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(200);
            while (std::chrono::steady_clock::now() < until) {}
        });
        other = (workers.load() & 2) != 0;
    }
    assert_true(other);
    tasks.set_spin(0.0);
    all_workers_at_once(tasks);  // each thread's next wait is without a spin
    // Well within the second they would have spun, however loaded the machine.
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(800);
    while (!tasks.asleep() && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    assert_true(tasks.asleep());
    tasks.use_pool(3);
    assert_true(tasks.spin() == 0.0);
    all_workers_at_once(tasks);
}

// Small light jobs back to back, the threads asleep: the first run on the
// caller, but a burst of them (over 2 ms with no pause over 1 ms) wakes the
// threads, and they take part in the jobs that follow.
void test_burst_wakes_threads(void **) {
    TaskSystem tasks;
    tasks.use_pool(2);
    const uint32_t min_range = 2048, count = 4 * min_range;
    let_pool_sleep();
    bool other = false;
    int jobs = 0;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (!other && std::chrono::steady_clock::now() < deadline) {
        std::atomic<uint32_t> workers{0};
        tasks.parallel_for_light(count, min_range, [&](uint32_t b, uint32_t e, uint32_t w) {
            workers.fetch_or(1u << w);
            // About 20 us a range, as a light pass over 2,048 particles.
            const auto until = std::chrono::steady_clock::now() + std::chrono::microseconds(20 * (e - b) / min_range);
            while (std::chrono::steady_clock::now() < until) {}
        });
        other = (workers.load() & 2) != 0;
        ++jobs;
    }
    assert_true(other);
    assert_true(jobs > 1);  // the first ran on the caller alone
}

// Jobs that meet threads in every state (spinning, asleep, waking up, arriving
// after the caller has closed the job, or in time for the last ranges): each
// item exactly once, and no thread still in a job when the next starts (the
// next job's items would be hit by the last one's function).
void test_jobs_meet_waking_threads(void **) {
    for (uint32_t threads : {2u, 3u}) {
        TaskSystem tasks;
        tasks.use_pool(threads);
        std::vector<std::atomic<uint32_t>> hits(60000);
        for (uint32_t round = 1; round <= 120; ++round) {
            // Now and then long asleep; otherwise idle for 0 to 1 ms, about
            // when the threads stop spinning and go to sleep.
            if (round % 20 == 0) let_pool_sleep();
            else std::this_thread::sleep_for(std::chrono::microseconds(53 * (round % 20)));
            const uint32_t count = 1000 + 1657 * round % 59000;
            const uint32_t min_range = round % 2 ? 64 : 2048;
            std::atomic<int> bad{0};
            tasks.parallel_for(count, min_range, [&](uint32_t b, uint32_t e, uint32_t w) {
                if (!(b < e && e <= count) || w >= threads) bad.fetch_add(1);
                for (uint32_t i = b; i < e && i < count; ++i)
                    if (hits[i].exchange(round) != round - 1) bad.fetch_add(1);
            }, round % 4 < 2);  // light jobs and others
            assert_int_equal(bad.load(), 0);
            for (uint32_t i = 0; i < count; ++i) assert_int_equal(hits[i].load(), round);
            for (uint32_t i = count; i < hits.size(); ++i) hits[i].store(round);
        }
    }
}

}  // namespace

int main() {
    const CMUnitTest tests[] = {
        cmocka_unit_test(test_pool_runs_workers_at_once),
        cmocka_unit_test(test_every_item_once),
        cmocka_unit_test(test_one_worker_inline),
        cmocka_unit_test(test_even_ranges),
        cmocka_unit_test(test_asleep_small_job_inline),
        cmocka_unit_test(test_spin),
        cmocka_unit_test(test_burst_wakes_threads),
        cmocka_unit_test(test_jobs_meet_waking_threads),
    };
    return cmocka_run_group_tests(tests, nullptr, nullptr);
}
