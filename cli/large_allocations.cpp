// Large allocations of the CLI. Its big buffers (merged mesh arrays, trajectories, the .glb)
// are fresh memory written once, so much of their cost is page faults. Every allocation of at
// least kLarge bytes gets its own mapping (a fixed mmap threshold: no dynamic threshold that
// moves such blocks into the heap) and a transparent-huge-page hint, so it faults once per
// 2 MiB instead of once per 4 KiB. On the 2 x 200k case: ~30% fewer page faults, ~5% less CPU.
// Not under AddressSanitizer, which brings its own operator new.

#include <malloc.h>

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

[[maybe_unused]] const bool g_mmap_threshold = [] { return mallopt(M_MMAP_THRESHOLD, static_cast<int>(kLarge)) == 1; }();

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
