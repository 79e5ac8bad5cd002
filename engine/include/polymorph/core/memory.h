#pragma once
// Memory hints for large buffers.

#include <cstddef>

namespace polymorph {

/// Asks the kernel to back the whole 2 MiB pages inside [p, p + bytes) with transparent huge
/// pages (Linux, THP mode "madvise"). Call it on a fresh buffer before its first write: one page
/// fault per 2 MiB instead of one per 4 KiB. Only a hint: a no-op for small ranges, on other
/// systems, or when the kernel says no; the contents and the meaning of the buffer never change.
void advise_huge_pages(void* p, std::size_t bytes);

}  // namespace polymorph
