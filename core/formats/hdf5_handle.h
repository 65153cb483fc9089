// The RAII handle and small helpers that crirl's HDF5 reader
// (hdf5_dataset.cc) and writers (hdf5_writer.cc) share. Internal to
// core/formats: nothing outside includes <hdf5.h>.
#ifndef CRIRL_CORE_FORMATS_HDF5_HANDLE_H_
#define CRIRL_CORE_FORMATS_HDF5_HANDLE_H_

#include <hdf5.h>

#include <string>
#include <utility>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"

namespace crirl::formats::hdf5 {

// Owns an HDF5 identifier.
class Handle {
 public:
  Handle() = default;
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, -1)), close_(o.close_) {}
  Handle& operator=(Handle&& o) noexcept {
    std::swap(id_, o.id_);
    std::swap(close_, o.close_);
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  ~Handle() {
    if (id_ >= 0 && close_ != nullptr) close_(id_);
  }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_ = -1;
  herr_t (*close_)(hid_t) = nullptr;
};

// libhdf5 prints its error stack to stderr by default; our messages say
// what went wrong instead.
inline void SilenceHdf5() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }

// A new (truncated) file for writing; NotFound when it cannot be created.
inline absl::StatusOr<Handle> CreateFile(const std::string& path) {
  SilenceHdf5();
  Handle file(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (!file.ok()) return absl::NotFoundError(absl::StrCat(path, ": cannot create"));
  return file;
}

inline bool Exists(hid_t loc, const std::string& name) { return H5Lexists(loc, name.c_str(), H5P_DEFAULT) > 0; }

}  // namespace crirl::formats::hdf5

#endif  // CRIRL_CORE_FORMATS_HDF5_HANDLE_H_
