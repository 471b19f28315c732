// The flame's memory (DESIGN.md, "Allocation"): every block a flame keeps
// comes from the host's hooks when its flame_config gives them (mem_alloc,
// mem_free), else from the C++ runtime. The hooks in force are the calling
// thread's current ones, which the C API sets for the duration of a call
// (MemoryScope: flame_create from the config, any other call from the
// flame's); each block records how it is to be given back, so that it is
// freed by what made it whatever thread or call frees it. Containers take
// Allocator<T> (Vector, String, Buffer in buffer.hpp), objects new_object().
#pragma once
#include <cstddef>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include "flame3d.h"

namespace flame3d {

struct MemoryHooks {
    flame_alloc_fn *alloc = nullptr;  // null: the C++ runtime's operator new
    flame_free_fn *free = nullptr;
    void *user = nullptr;
};

// These hooks (null: the runtime's) are the calling thread's while it lives;
// the outer ones again after.
class MemoryScope {
public:
    explicit MemoryScope(const MemoryHooks *hooks) noexcept;
    ~MemoryScope();
    MemoryScope(const MemoryScope &) = delete;
    MemoryScope &operator=(const MemoryScope &) = delete;

private:
    const MemoryHooks *outer_;
};

// n bytes aligned to align (a power of two; at least 16, and 64 for blocks of
// 4 KB or more), from the current hooks. Throws std::bad_alloc.
void *allocate(std::size_t n, std::size_t align);
// A block of allocate(), given back to what made it. Null: nothing.
void deallocate(void *p) noexcept;

template <class T>
struct Allocator {
    using value_type = T;
    Allocator() noexcept = default;
    template <class U>
    Allocator(const Allocator<U> &) noexcept {}
    T *allocate(std::size_t n) {
        if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_alloc();
        return static_cast<T *>(flame3d::allocate(n * sizeof(T), alignof(T)));
    }
    void deallocate(T *p, std::size_t) noexcept { flame3d::deallocate(p); }
    // Stateless (each block knows its owner): all are equal.
    template <class U>
    bool operator==(const Allocator<U> &) const noexcept { return true; }
    template <class U>
    bool operator!=(const Allocator<U> &) const noexcept { return false; }
};

template <class T>
using Vector = std::vector<T, Allocator<T>>;
using String = std::basic_string<char, std::char_traits<char>, Allocator<char>>;

template <class T, class... Args>
T *new_object(Args &&...args) {
    void *p = allocate(sizeof(T), alignof(T));
    try {
        return ::new (p) T(std::forward<Args>(args)...);
    } catch (...) {
        deallocate(p);
        throw;
    }
}

template <class T>
void delete_object(T *p) noexcept {
    if (!p) return;
    p->~T();
    deallocate(p);
}

}  // namespace flame3d
