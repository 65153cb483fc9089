// The LZF filter of HDF5 (filter id 32000, h5py's `compression="lzf"`),
// decoding only, on Debian's liblzf.
//
// Why not Debian's hdf5-plugin-lzf: in Debian 12 its liblzf_filter.so does
// not link liblzf, so libhdf5 cannot dlopen it ("undefined symbol:
// lzf_decompress") and every LZF dataset fails to read. Registering the
// filter in the process makes libhdf5 use it without searching plugins.
#ifndef CRIRL_CORE_FORMATS_HDF5_LZF_FILTER_H_
#define CRIRL_CORE_FORMATS_HDF5_LZF_FILTER_H_

namespace crirl::formats {

// h5py's registered filter id (H5PY_FILTER_LZF).
inline constexpr int kHdf5LzfFilterId = 32000;

// Registers the decoder with libhdf5 once per process (thread-safe; later
// calls do nothing). False when libhdf5 refused the registration.
bool RegisterHdf5LzfFilter();

}  // namespace crirl::formats

#endif  // CRIRL_CORE_FORMATS_HDF5_LZF_FILTER_H_
