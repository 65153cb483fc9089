// crirl::io is the former name of crirl::formats (the one namespace of
// core/formats): callers outside core/formats that still write io:: compile
// until they are moved to formats::, then this header goes.
#ifndef CRIRL_CORE_FORMATS_IO_NAMESPACE_H_
#define CRIRL_CORE_FORMATS_IO_NAMESPACE_H_

namespace crirl::formats {}
namespace crirl {
namespace io = formats;
}  // namespace crirl

#endif  // CRIRL_CORE_FORMATS_IO_NAMESPACE_H_
