#include "proto/convert/mapped_bytes.h"

#include <sys/mman.h>

#include <algorithm>
#include <cstring>
#include <new>
#include <utility>

namespace crirl::convert {
namespace {

// The first mapping; then the capacity doubles.
constexpr size_t kMinCapacity = size_t{1} << 20;

}  // namespace

MappedBytes::~MappedBytes() {
  if (data_ != nullptr) munmap(data_, capacity_);
}

MappedBytes::MappedBytes(MappedBytes&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)),
      size_(std::exchange(other.size_, 0)),
      capacity_(std::exchange(other.capacity_, 0)) {}

MappedBytes& MappedBytes::operator=(MappedBytes&& other) noexcept {
  if (this != &other) {
    if (data_ != nullptr) munmap(data_, capacity_);
    data_ = std::exchange(other.data_, nullptr);
    size_ = std::exchange(other.size_, 0);
    capacity_ = std::exchange(other.capacity_, 0);
  }
  return *this;
}

void MappedBytes::Reserve(size_t capacity) {
  if (capacity <= capacity_) return;
  void* mapped = MAP_FAILED;
  if (data_ == nullptr) {
    mapped = mmap(nullptr, capacity, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  } else {
#ifdef MREMAP_MAYMOVE
    mapped = mremap(data_, capacity_, capacity, MREMAP_MAYMOVE);
#else
    mapped = mmap(nullptr, capacity, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (mapped != MAP_FAILED) {
      std::memcpy(mapped, data_, size_);
      munmap(data_, capacity_);
    }
#endif
  }
  if (mapped == MAP_FAILED) throw std::bad_alloc();
  data_ = static_cast<char*>(mapped);
  capacity_ = capacity;
}

char* MappedBytes::Extend(size_t n) {
  if (n > capacity_ - size_) {
    if (n > (~size_t{0} >> 2) - size_) throw std::bad_alloc();
    const size_t wanted = std::max({kMinCapacity, 2 * capacity_, size_ + n});
    Reserve((wanted + kMinCapacity - 1) / kMinCapacity * kMinCapacity);  // whole pages
  }
  char* at = data_ + size_;
  size_ += n;
  return at;
}

void MappedBytes::Append(std::string_view bytes) {
  if (bytes.empty()) return;
  std::memcpy(Extend(bytes.size()), bytes.data(), bytes.size());
}

}  // namespace crirl::convert
