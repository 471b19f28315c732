#include "memory.hpp"

#include <algorithm>
#include <cstdint>

namespace flame3d {

namespace {
thread_local const MemoryHooks *current = nullptr;

// Just before each block the caller gets: how to give back the whole one
// (32 bytes with its alignment, so that the block after it is 16-aligned).
struct alignas(16) Header {
    flame_free_fn *free;  // null: operator delete
    void *user;
    void *block;
};
static_assert(sizeof(Header) == 32, "the header's size and the blocks' alignment");
}  // namespace

MemoryScope::MemoryScope(const MemoryHooks *hooks) noexcept : outer_(current) {
    current = hooks && hooks->alloc ? hooks : nullptr;
}

MemoryScope::~MemoryScope() { current = outer_; }

void *allocate(std::size_t n, std::size_t align) {
    align = std::max<std::size_t>(align, n >= 4096 ? 64 : alignof(Header));
    if (n > static_cast<std::size_t>(-1) - sizeof(Header) - align) throw std::bad_alloc();
    const std::size_t total = n + sizeof(Header) + align - 1;
    const MemoryHooks *h = current;
    void *block = h ? h->alloc(h->user, total) : ::operator new(total);
    if (!block) throw std::bad_alloc();
    const std::uintptr_t start = reinterpret_cast<std::uintptr_t>(block) + sizeof(Header);
    const std::uintptr_t at = (start + align - 1) & ~static_cast<std::uintptr_t>(align - 1);
    Header *header = reinterpret_cast<Header *>(at - sizeof(Header));
    header->free = h ? h->free : nullptr;
    header->user = h ? h->user : nullptr;
    header->block = block;
    return reinterpret_cast<void *>(at);
}

void deallocate(void *p) noexcept {
    if (!p) return;
    const Header *header = reinterpret_cast<const Header *>(static_cast<char *>(p) - sizeof(Header));
    if (header->free) header->free(header->user, header->block);
    else ::operator delete(header->block);
}

}  // namespace flame3d
