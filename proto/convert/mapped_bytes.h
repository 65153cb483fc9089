// A growable byte buffer in its own anonymous memory mapping, for the
// serialised content of an upload (tens to hundreds of MiB).
//
// Why not std::string: doubling a string copies it (old and new buffers
// resident together) and frees each old buffer through malloc, which raises
// glibc's dynamic mmap/trim thresholds so that later allocations come from
// the heap and freed memory stays resident. Here the mapping grows in place
// (mremap: no copy, untouched capacity is not resident) and is returned to
// the system on destruction.
//
// Move-only. Allocation failure throws std::bad_alloc, as std::string does.
#ifndef CRIRL_PROTO_CONVERT_MAPPED_BYTES_H_
#define CRIRL_PROTO_CONVERT_MAPPED_BYTES_H_

#include <cstddef>
#include <string_view>

namespace crirl::convert {

class MappedBytes {
 public:
  MappedBytes() = default;
  ~MappedBytes();
  MappedBytes(MappedBytes&& other) noexcept;
  MappedBytes& operator=(MappedBytes&& other) noexcept;
  MappedBytes(const MappedBytes&) = delete;
  MappedBytes& operator=(const MappedBytes&) = delete;

  // Grows the buffer by `n` bytes and returns where they start (their
  // contents are unspecified until written).
  char* Extend(size_t n);
  void Append(std::string_view bytes);
  // Drops the bytes, keeping the mapping for reuse.
  void Clear() { size_ = 0; }

  size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  std::string_view view() const { return std::string_view(data_, size_); }

 private:
  void Reserve(size_t capacity);

  char* data_ = nullptr;
  size_t size_ = 0;
  size_t capacity_ = 0;  // bytes mapped at data_
};

}  // namespace crirl::convert

#endif  // CRIRL_PROTO_CONVERT_MAPPED_BYTES_H_
