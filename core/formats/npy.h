// numpy's .npy array format (versions 1.0, 2.0, 3.0): a magic string, a
// header holding a Python dict literal {'descr': '<f8', 'fortran_order':
// False, 'shape': (3, 4), } and the raw data. Reads booleans, signed and
// unsigned integers of 1-8 bytes and 4- / 8-byte floats in either byte order
// (values as doubles); object arrays (pickles) are refused. Internal to
// core/formats.
#ifndef CRIRL_CORE_FORMATS_NPY_H_
#define CRIRL_CORE_FORMATS_NPY_H_

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "core/formats/episode_arrays.h"

namespace crirl::formats {

// Parses a whole .npy file held in `bytes`; `label` names it in errors
// ("t.npz:obs.npy"). Arrays of rank 0 or above 2 are InvalidArgument.
absl::StatusOr<NumericArray> ParseNpy(std::string_view bytes, const std::string& label);

// The .npy encoding of `array` (version 1.0): little-endian int64 when
// `array.integral`, float64 otherwise; `as_bool` writes '|b1' (0 / 1).
std::string SerializeNpy(const NumericArray& array, bool as_bool = false);

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_NPY_H_
