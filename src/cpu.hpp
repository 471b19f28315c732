// What the CPU can run, asked once, for the kernels picked at run time
// (x86-64 with GCC or Clang; false elsewhere), and the attribute of the
// helpers that AVX-512 kernels inline. The checks see the OS's support too
// (libgcc and compiler-rt check that it saves the zmm registers), and
// __builtin_cpu_init makes them right even before static constructors have
// run (a host's global object that steps a flame).
#pragma once

#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
#define FLAME_X86 1
#define FLAME_AVX512_INLINE __attribute__((target("avx512f"), always_inline)) inline
#else
#define FLAME_X86 0
#endif

namespace flame3d {

#if FLAME_X86
inline bool cpu_avx512f() {
    static const bool yes = [] {
        __builtin_cpu_init();
        return __builtin_cpu_supports("avx512f") != 0;
    }();
    return yes;
}
inline bool cpu_avx512dq() {
    static const bool yes = [] {
        __builtin_cpu_init();
        return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq");
    }();
    return yes;
}
inline bool cpu_avx2() {
    static const bool yes = [] {
        __builtin_cpu_init();
        return __builtin_cpu_supports("avx2") != 0;
    }();
    return yes;
}
#else
inline bool cpu_avx512f() { return false; }
inline bool cpu_avx512dq() { return false; }
inline bool cpu_avx2() { return false; }
#endif

}  // namespace flame3d
