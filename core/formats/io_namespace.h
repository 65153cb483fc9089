// crirl::io is the former name of crirl::formats (the one namespace of
// core/formats). The last caller that still writes io:: is client/cli/plot.cc
// (through svg_plot.h, the only header that includes this one); once it
// writes formats::, this header goes.
#ifndef CRIRL_CORE_FORMATS_IO_NAMESPACE_H_
#define CRIRL_CORE_FORMATS_IO_NAMESPACE_H_

namespace crirl::formats {}
namespace crirl {
namespace io = formats;
}  // namespace crirl

#endif  // CRIRL_CORE_FORMATS_IO_NAMESPACE_H_
