#pragma once
// Transparent huge pages for large buffers that are about to be filled.

#include <cstddef>
#include <cstdlib>
#include <new>

namespace pivotal::io::detail {

/// Advises the kernel to back the 2 MiB-aligned part of [data, data + bytes)
/// with transparent huge pages, before anything touches it. A fresh 48 MB
/// buffer is 12 000 first-touch faults in 4 KiB pages, which on a virtual
/// machine cost more than filling it (BENCHMARK.md, "Digitizing"); in huge
/// pages, 24. Only a hint: without transparent huge pages (another OS, or
/// `never` in /sys/kernel/mm/transparent_hugepage/enabled) it does nothing,
/// and the buffer is the same either way.
void adviseHugePages(const void* data, std::size_t bytes);

/// A std::vector allocator for buffers that are built once and then read:
/// a request of 1 MiB or more gets memory aligned to 2 MiB, rounded up to
/// whole 2 MiB pages, and advised for huge pages before anything touches
/// it (a reserve() or resize() then faults it in 2 MiB at a time). Smaller
/// requests are plain operator new. Used for the mesh index, whose build
/// was mostly first-touch faults (BENCHMARK.md, "Surface registration").
template <class T>
struct HugePageAllocator {
  static_assert(alignof(T) <= __STDCPP_DEFAULT_NEW_ALIGNMENT__, "small requests get operator new's alignment only");
  using value_type = T;
  static constexpr std::size_t kHuge = std::size_t{2} << 20;
  static constexpr std::size_t kMin = std::size_t{1} << 20;

  HugePageAllocator() noexcept = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) noexcept {}  // NOLINT: rebinding is implicit

  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T) - kHuge) throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kMin) return static_cast<T*>(::operator new(bytes));
    void* p = nullptr;
    if (::posix_memalign(&p, kHuge, rounded(bytes)) != 0) throw std::bad_alloc();
    adviseHugePages(p, rounded(bytes));
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) noexcept {
    if (n * sizeof(T) < kMin)
      ::operator delete(p);
    else
      std::free(p);
  }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const noexcept {
    return true;
  }
  template <class U>
  bool operator!=(const HugePageAllocator<U>&) const noexcept {
    return false;
  }

 private:
  static std::size_t rounded(std::size_t bytes) { return (bytes + kHuge - 1) / kHuge * kHuge; }
};

}  // namespace pivotal::io::detail
