#include "core/formats/hdf5_lzf_filter.h"

#include <hdf5.h>
#include <lzf.h>

#include <cerrno>
#include <cstdlib>

namespace crirl::formats {
namespace {

// A chunk never decodes to more than this (libhdf5 limits chunks to 4 GiB).
constexpr size_t kMaxChunkBytes = size_t{1} << 32;

// H5Z_func_t: decodes *buf (nbytes compressed) in place of it. h5py's
// encoder stores the chunk's decoded size as cd_values[2] (its set_local);
// without it the buffer grows until lzf_decompress fits (E2BIG). Returns
// the decoded size, 0 on failure (libhdf5 then fails the read).
size_t LzfDecode(unsigned int flags, size_t cd_nelmts, const unsigned int cd_values[], size_t nbytes,
                 size_t* buf_size, void** buf) {
  if ((flags & H5Z_FLAG_REVERSE) == 0) return 0;  // encoding: crirl never writes LZF
  size_t out_size = (cd_nelmts >= 3 && cd_values[2] != 0) ? cd_values[2] : *buf_size;
  while (out_size > 0 && out_size <= kMaxChunkBytes) {
    void* out = std::malloc(out_size);
    if (out == nullptr) return 0;
    const unsigned int n = lzf_decompress(*buf, static_cast<unsigned int>(nbytes), out,
                                          static_cast<unsigned int>(out_size));
    if (n != 0) {
      std::free(*buf);
      *buf = out;
      *buf_size = out_size;
      return n;
    }
    std::free(out);
    if (errno != E2BIG) return 0;  // EINVAL: corrupt data
    out_size += *buf_size;
  }
  return 0;
}

bool Register() {
  if (H5Zfilter_avail(kHdf5LzfFilterId) > 0) {
    // Someone registered it already (a plugin that loaded): keep theirs.
    return true;
  }
  static const H5Z_class2_t kLzf = {
      H5Z_CLASS_T_VERS, static_cast<H5Z_filter_t>(kHdf5LzfFilterId),
      /*encoder_present=*/0, /*decoder_present=*/1, "lzf (crirl, liblzf)",
      /*can_apply=*/nullptr, /*set_local=*/nullptr, LzfDecode};
  return H5Zregister(&kLzf) >= 0;
}

}  // namespace

bool RegisterHdf5LzfFilter() {
  static const bool registered = Register();
  return registered;
}

}  // namespace crirl::formats
