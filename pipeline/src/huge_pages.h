#pragma once
// Transparent huge pages for large buffers that are about to be filled.

#include <cstddef>

namespace pivotal::io::detail {

/// Advises the kernel to back the 2 MiB-aligned part of [data, data + bytes)
/// with transparent huge pages, before anything touches it. A fresh 48 MB
/// buffer is 12 000 first-touch faults in 4 KiB pages, which on a virtual
/// machine cost more than filling it (BENCHMARK.md, "Digitizing"); in huge
/// pages, 24. Only a hint: without transparent huge pages (another OS, or
/// `never` in /sys/kernel/mm/transparent_hugepage/enabled) it does nothing,
/// and the buffer is the same either way.
void adviseHugePages(const void* data, std::size_t bytes);

}  // namespace pivotal::io::detail
