// Scratch arrays reserved at creation for the particle capacity: a
// std::vector (in the flame's memory, src/memory.hpp) whose resize() leaves
// elements of trivial types uninitialised,
// so that the memory is reserved but not written. A large block then comes
// from pages the system has not handed over yet, and a flame resides in only
// what it uses: a candle of 80 particles at the default capacity of 16,384
// took 11.7 MB of resident memory and 28 to 46 ms in flame_create when every
// array was zero-filled, 0.7 MB and 2 ms now (the page faults of this
// project's virtual machine cost about 10 us a page; docs/performance.md,
// "Allocation and memory").
//
// Every such array is written before it is read: the particle store up to
// its count, the renderer's splats and bins per render, the tree's cells per
// build. FLAME_POISON_SCRATCH (the sanitiser build of make test) fills new
// elements with all-ones bytes instead (NaN in a float or a double), so that
// a read before a write shows up as NaN or a wild index in the tests.
#pragma once
#include <cstring>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

#include "memory.hpp"

namespace flame3d {

template <class T>
struct DefaultInitAllocator : Allocator<T> {
    template <class U>
    struct rebind {
        using other = DefaultInitAllocator<U>;
    };
    DefaultInitAllocator() noexcept = default;
    template <class U>
    DefaultInitAllocator(const DefaultInitAllocator<U> &) noexcept {}
    // Value-less construction default-initialises: nothing for a trivial
    // type (a class with member initialisers still runs them).
    template <class U>
    void construct(U *p) noexcept(std::is_nothrow_default_constructible<U>::value) {
#ifdef FLAME_POISON_SCRATCH
        if (std::is_trivially_default_constructible<U>::value) std::memset(static_cast<void *>(p), 0xff, sizeof(U));
#endif
        ::new (static_cast<void *>(p)) U;
    }
    template <class U, class... Args>
    void construct(U *p, Args &&...args) {
        ::new (static_cast<void *>(p)) U(std::forward<Args>(args)...);
    }
};

template <class T>
using Buffer = std::vector<T, DefaultInitAllocator<T>>;

}  // namespace flame3d
