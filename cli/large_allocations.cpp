// Large allocations of the CLI. Its big buffers (merged mesh arrays, trajectories, the .glb)
// are mostly fresh memory written once, so much of their cost is page faults. Every
// allocation of at least kLarge bytes gets a transparent-huge-page hint, so the fresh parts
// fault once per 2 MiB instead of once per 4 KiB. glibc's dynamic mmap threshold is left alone:
// freed blocks below its 32 MiB cap are reused from the heap without new faults or zeroing
// (a fixed 4 MiB threshold, tried too, made every such block a fresh mapping the kernel has to
// clear). On the 2 x 200k case: ~180k -> ~49k page faults, user + sys ~5.8 s -> ~3.8 s.
// Not under AddressSanitizer, which brings its own operator new.

#include <cstdlib>
#include <new>

#include "polymorph/core/memory.h"

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define POLYMORPH_CLI_ASAN 1
#endif
#endif
#if defined(__SANITIZE_ADDRESS__)
#define POLYMORPH_CLI_ASAN 1
#endif

#if !defined(POLYMORPH_CLI_ASAN)

namespace {

constexpr std::size_t kLarge = std::size_t{4} << 20;

void* allocate(std::size_t n) {
  if (n == 0) n = 1;
  for (;;) {
    if (void* p = std::malloc(n)) {
      if (n >= kLarge) polymorph::advise_huge_pages(p, n);
      return p;
    }
    std::new_handler h = std::get_new_handler();
    if (!h) throw std::bad_alloc();
    h();
  }
}

}  // namespace

void* operator new(std::size_t n) { return allocate(n); }
void* operator new[](std::size_t n) { return allocate(n); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

#endif
