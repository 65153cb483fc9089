#include "core/formats/dataset_reader.h"

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <streambuf>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "core/base/validate.h"
#include "core/formats/continuous_csv.h"
#include "core/formats/csv.h"
#include "core/formats/hdf5_dataset.h"
#include "core/formats/jsonl_dataset.h"
#include "core/formats/npz_dataset.h"
#include "core/formats/whole_file.h"

namespace crirl::formats {
namespace {

absl::string_view Av(std::string_view s) { return absl::string_view(s.data(), s.size()); }

std::string_view TrimView(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

bool IsContentLine(std::string_view line) {
  const std::string_view t = TrimView(line);
  return !t.empty() && t.front() != '#';
}

// True if the header (the first content line) of `text` starts with a
// column with an empty name (the index pandas writes).
bool HasUnnamedFirstColumn(std::string_view text) {
  for (size_t pos = 0; pos < text.size();) {
    const size_t end = std::min(text.find('\n', pos), text.size());
    std::string_view line = text.substr(pos, end - pos);
    if (pos == 0 && line.substr(0, 3) == "\xEF\xBB\xBF") line.remove_prefix(3);
    if (IsContentLine(line)) return TrimView(line).front() == ',';
    pos = end + 1;
  }
  return false;
}

// Rewrites a foreign CSV / TSV into crirl's CSV, line for line (so the CSV
// readers' line numbers stay the file's): tabs become commas, header names
// are renamed per options.columns, columns mapped to "-" and a first column
// with an empty name (the index pandas writes) are dropped from every row.
absl::StatusOr<std::string> NormaliseCsv(const std::string& path, bool tsv, const DatasetReadOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat(path, ": cannot open"));
  // Read straight into the string (a stringstream would hold two copies).
  std::string text;
  std::error_code size_error;
  const std::uintmax_t size = std::filesystem::file_size(path, size_error);
  if (!size_error) text.reserve(static_cast<size_t>(size));
  for (char block[1 << 16]; in.read(block, sizeof block) || in.gcount() > 0;) {
    text.append(block, static_cast<size_t>(in.gcount()));
  }
  if (in.bad()) return absl::DataLossError(absl::StrCat(path, ": read error"));
  if (!tsv && options.columns.empty() && options.kind != DataKind::kContinuous) {
    // Fast path: crirl's own CSV, unless the first column is an unnamed index.
    if (!HasUnnamedFirstColumn(text)) return text;
  }
  std::vector<std::string> lines = absl::StrSplit(text, '\n');
  const char sep = tsv ? '\t' : ',';
  std::map<std::string, std::string> to_field;
  for (const auto& [field, name] : options.columns) to_field[name] = field;
  std::vector<bool> keep;
  bool header_done = false;
  for (size_t i = 0; i < lines.size(); ++i) {
    std::string& line = lines[i];
    std::string_view view = line;
    std::string bom;
    if (i == 0 && view.substr(0, 3) == "\xEF\xBB\xBF") {
      bom = "\xEF\xBB\xBF";
      view.remove_prefix(3);
    }
    if (!IsContentLine(view)) continue;
    std::string cr;
    if (!view.empty() && view.back() == '\r') {
      cr = "\r";
      view.remove_suffix(1);
    }
    if (tsv && view.find(',') != std::string_view::npos) {
      return absl::InvalidArgumentError(absl::StrCat(path, ":", i + 1, ": a comma in a tab-separated file"));
    }
    std::vector<std::string> fields = absl::StrSplit(Av(view), sep);
    if (!header_done) {
      header_done = true;
      keep.assign(fields.size(), true);
      std::vector<std::string> unused;
      for (const auto& [field, name] : options.columns) unused.push_back(name);
      for (size_t c = 0; c < fields.size(); ++c) {
        std::string name(TrimView(fields[c]));
        auto m = to_field.find(name);
        if (c == 0 && name.empty()) {
          keep[c] = false;  // pandas' unnamed index column
        } else if (m != to_field.end()) {
          unused.erase(std::remove(unused.begin(), unused.end(), name), unused.end());
          if (m->second == "-") keep[c] = false;
          else name = m->second;
        } else {
          // A mapped vector family: --column state=obs reads obs_0, obs_1, ...
          for (const auto& [field, prefix] : options.columns) {
            if ((field == "state" || field == "action") && name.size() > prefix.size() + 1 &&
                name.compare(0, prefix.size() + 1, prefix + "_") == 0 &&
                std::all_of(name.begin() + prefix.size() + 1, name.end(), [](char ch) { return std::isdigit(static_cast<unsigned char>(ch)); })) {
              unused.erase(std::remove(unused.begin(), unused.end(), prefix), unused.end());
              name = field + name.substr(prefix.size());
              break;
            }
          }
        }
        // Forced continuous data with scalar columns: state -> state_0.
        if (options.kind == DataKind::kContinuous && (name == "state" || name == "action")) name += "_0";
        fields[c] = name;
      }
      if (!unused.empty()) {
        return absl::InvalidArgumentError(absl::StrCat(path, ": --column names [", absl::StrJoin(unused, ", "),
                                                       "], which the header does not have"));
      }
    }
    std::string out = bom;
    bool first = true;
    for (size_t c = 0; c < fields.size(); ++c) {
      if (c < keep.size() && !keep[c]) continue;
      if (!first) out.push_back(',');
      first = false;
      out += fields[c];
    }
    line = out + cr;
  }
  return absl::StrJoin(lines, "\n");
}

// A read-only stream buffer over text in memory (borrowed).
class ViewStreamBuf : public std::streambuf {
 public:
  explicit ViewStreamBuf(std::string_view text) {
    char* begin = const_cast<char*>(text.data());  // never written: get area only
    setg(begin, begin, begin + text.size());
  }
};

class CsvReader : public DatasetReader {
 public:
  explicit CsvReader(bool tsv) : tsv_(tsv) {}
  absl::StatusOr<TrajectoryData> Read(const std::string& path, const DatasetReadOptions& options) const override {
    absl::StatusOr<std::string> text = NormaliseCsv(path, tsv_, options);
    if (!text.ok()) return text.status();
    // Streams over the text itself (an istringstream would copy it).
    ViewStreamBuf detect_buffer(*text);
    std::istream detect(&detect_buffer);
    const bool continuous = formats::DetectTrajectoryFormat(detect) == formats::TrajectoryFormat::kContinuous;
    ViewStreamBuf buffer(*text);
    std::istream in(&buffer);
    if (continuous) {
      if (options.kind == DataKind::kFinite) {
        return absl::InvalidArgumentError(absl::StrCat(path, ": continuous columns (state_0..), but --kind finite"));
      }
      formats::ContinuousCsvOptions csv;
      csv.gamma = options.gamma;
      absl::StatusOr<ContinuousDataset> d = formats::ReadContinuousTrajectories(in, path, csv);
      if (!d.ok()) return d.status();
      return TrajectoryData(std::move(*d));
    }
    formats::TrajectoryCsvOptions csv;
    csv.num_states = options.num_states;
    csv.num_actions = options.num_actions;
    csv.gamma = options.gamma;
    absl::StatusOr<FiniteDataset> d = formats::ReadFiniteTrajectories(in, path, csv);
    if (!d.ok()) return d.status();
    return TrajectoryData(std::move(*d));
  }

 private:
  bool tsv_;
};

template <auto kRead>
class FunctionReader : public DatasetReader {
 public:
  absl::StatusOr<TrajectoryData> Read(const std::string& path, const DatasetReadOptions& options) const override {
    return kRead(path, options);
  }
};

absl::Status WriteCsv(const TrajectoryData& data, const std::string& path, bool tsv) {
  std::ostringstream out;
  absl::Status st = IsFinite(data) ? formats::WriteFiniteTrajectories(std::get<FiniteDataset>(data), out)
                                   : formats::WriteContinuousTrajectories(std::get<ContinuousDataset>(data), out);
  if (!st.ok()) return st;
  std::string text = out.str();
  if (tsv) std::replace(text.begin(), text.end(), ',', '\t');
  return WriteWholeFile(text, path);
}

}  // namespace

absl::StatusOr<DatasetFormat> ParseDatasetFormat(std::string_view name) {
  const std::string n = absl::AsciiStrToLower(Av(name));
  if (n == "auto" || n.empty()) return DatasetFormat::kAuto;
  if (n == "csv") return DatasetFormat::kCsv;
  if (n == "tsv") return DatasetFormat::kTsv;
  if (n == "hdf5" || n == "h5") return DatasetFormat::kHdf5;
  if (n == "minari") return DatasetFormat::kMinari;
  if (n == "d4rl") return DatasetFormat::kD4rl;
  if (n == "npz" || n == "imitation") return DatasetFormat::kNpz;
  if (n == "jsonl" || n == "ndjson") return DatasetFormat::kJsonl;
  return absl::InvalidArgumentError(
      absl::StrCat("--format: \"", n, "\" is not one of auto, csv, tsv, hdf5, minari, d4rl, npz, jsonl"));
}

std::string_view DatasetFormatName(DatasetFormat format) {
  switch (format) {
    case DatasetFormat::kAuto: return "auto";
    case DatasetFormat::kCsv: return "csv";
    case DatasetFormat::kTsv: return "tsv";
    case DatasetFormat::kHdf5: return "hdf5";
    case DatasetFormat::kNpz: return "npz";
    case DatasetFormat::kJsonl: return "jsonl";
    case DatasetFormat::kMinari: return "minari";
    case DatasetFormat::kD4rl: return "d4rl";
  }
  return "auto";
}

absl::StatusOr<DatasetFormat> FormatFromPath(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) return DatasetFormat::kMinari;
  const std::string ext = absl::AsciiStrToLower(std::filesystem::path(path).extension().string());
  if (ext == ".csv" || ext == ".txt") return DatasetFormat::kCsv;
  if (ext == ".tsv" || ext == ".tab") return DatasetFormat::kTsv;
  if (ext == ".h5" || ext == ".hdf5" || ext == ".hdf" || ext == ".he5") return DatasetFormat::kHdf5;
  if (ext == ".npz") return DatasetFormat::kNpz;
  if (ext == ".jsonl" || ext == ".ndjson" || ext == ".json") return DatasetFormat::kJsonl;
  return absl::InvalidArgumentError(absl::StrCat(
      path, ": cannot tell the format from the extension \"", ext,
      "\"; pass --format csv|tsv|hdf5|npz|jsonl"));
}

std::unique_ptr<DatasetReader> MakeDatasetReader(DatasetFormat format) {
  switch (format) {
    case DatasetFormat::kHdf5:
    case DatasetFormat::kMinari:
    case DatasetFormat::kD4rl: return std::make_unique<FunctionReader<ReadHdf5Dataset>>();
    case DatasetFormat::kNpz: return std::make_unique<FunctionReader<ReadNpzDataset>>();
    case DatasetFormat::kJsonl: return std::make_unique<FunctionReader<ReadJsonlDataset>>();
    case DatasetFormat::kTsv: return std::make_unique<CsvReader>(/*tsv=*/true);
    case DatasetFormat::kCsv:
    case DatasetFormat::kAuto: return std::make_unique<CsvReader>(/*tsv=*/false);
  }
  return nullptr;
}

absl::StatusOr<TrajectoryData> ReadDataset(const std::string& path, DatasetFormat format,
                                           const DatasetReadOptions& options) {
  if (format == DatasetFormat::kAuto) {
    absl::StatusOr<DatasetFormat> f = FormatFromPath(path);
    if (!f.ok()) return f.status();
    format = *f;
  }
  for (const auto& [field, name] : options.columns) {
    if (format == DatasetFormat::kHdf5 || format == DatasetFormat::kMinari || format == DatasetFormat::kD4rl ||
        format == DatasetFormat::kNpz) {
      const std::string_view family = format == DatasetFormat::kNpz ? "npz" : "hdf5";
      return absl::InvalidArgumentError(absl::StrCat("--column ", field, "=", name, ": ", Av(family),
                                                     " files have fixed keys; --column applies to csv, tsv and jsonl"));
    }
  }
  if (!options.observation_key.empty() && format != DatasetFormat::kHdf5 && format != DatasetFormat::kMinari &&
      format != DatasetFormat::kD4rl) {
    return absl::InvalidArgumentError(absl::StrCat("--obs-key ", options.observation_key, ": ",
                                                   Av(DatasetFormatName(format)),
                                                   " files have no Dict observations; --obs-key applies to hdf5"));
  }
  absl::StatusOr<TrajectoryData> data = MakeDatasetReader(format)->Read(path, options);
  if (!data.ok()) return data.status();
  if (options.kind == DataKind::kFinite && !IsFinite(*data)) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": continuous data, but --kind finite"));
  }
  if (options.kind == DataKind::kContinuous && IsFinite(*data)) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": finite data, but --kind continuous"));
  }
  return data;
}

ContinuousCsvStream::~ContinuousCsvStream() {
  episodes_.reset();  // reads the mapping
  if (data_ != nullptr) munmap(data_, size_);
}

std::unique_ptr<ContinuousCsvStream> OpenContinuousCsvStream(const std::string& path,
                                                             DatasetFormat format,
                                                             const DatasetReadOptions& options) {
  if (format == DatasetFormat::kAuto) {
    absl::StatusOr<DatasetFormat> f = FormatFromPath(path);
    if (!f.ok()) return nullptr;
    format = *f;
  }
  if (format != DatasetFormat::kCsv || !options.columns.empty() || options.kind != DataKind::kAuto ||
      !options.observation_key.empty()) {
    return nullptr;
  }
  std::unique_ptr<ContinuousCsvStream> stream(new ContinuousCsvStream);
  stream->gamma_ = options.gamma != 0.0 ? options.gamma : ContinuousDataset().gamma;
  if (!CheckDiscount(stream->gamma_).ok()) return nullptr;
  const int fd = open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return nullptr;
  struct stat st;
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode) || st.st_size == 0) {
    close(fd);
    return nullptr;
  }
  stream->size_ = static_cast<size_t>(st.st_size);
  // MAP_POPULATE: the page-cache pages are mapped in one go rather than by
  // one fault per few pages as the parser advances.
  void* data = mmap(nullptr, stream->size_, PROT_READ, MAP_PRIVATE | MAP_POPULATE, fd, 0);
  close(fd);
  if (data == MAP_FAILED) return nullptr;
  stream->data_ = data;
  const std::string_view text(static_cast<const char*>(data), stream->size_);
  // As NormaliseCsv's fast path: a first column with an empty name (an
  // index) is rewritten there, so such a file is not streamed.
  if (HasUnnamedFirstColumn(text)) return nullptr;
  ViewStreamBuf detect_buffer(text);
  std::istream detect(&detect_buffer);
  if (formats::DetectTrajectoryFormat(detect) != formats::TrajectoryFormat::kContinuous) return nullptr;
  absl::StatusOr<std::unique_ptr<formats::ContinuousCsvEpisodes>> episodes =
      formats::ContinuousCsvEpisodes::Open(text, path);
  if (!episodes.ok()) return nullptr;
  stream->episodes_ = std::move(*episodes);
  return stream;
}

absl::Status WriteDataset(const TrajectoryData& data, const std::string& path, DatasetFormat format) {
  if (format == DatasetFormat::kAuto) {
    absl::StatusOr<DatasetFormat> f = FormatFromPath(path);
    if (!f.ok()) return f.status();
    format = *f;
  }
  absl::Status valid = IsFinite(data) ? ValidateDataset(std::get<FiniteDataset>(data))
                                      : ValidateContinuousDataset(std::get<ContinuousDataset>(data));
  if (!valid.ok()) return valid;
  switch (format) {
    case DatasetFormat::kHdf5: return WriteHdf5Dataset(data, path);
    case DatasetFormat::kMinari: return WriteMinariDirectory(data, path);
    case DatasetFormat::kD4rl: return WriteD4rlHdf5(data, path);
    case DatasetFormat::kNpz: return WriteNpzDataset(data, path);
    case DatasetFormat::kJsonl: return WriteJsonlDataset(data, path);
    case DatasetFormat::kTsv: return WriteCsv(data, path, /*tsv=*/true);
    default: return WriteCsv(data, path, /*tsv=*/false);
  }
}

absl::StatusOr<std::pair<std::string, std::string>> ParseColumnMapping(std::string_view spec) {
  const size_t eq = spec.find('=');
  if (eq == std::string_view::npos || eq == 0 || eq + 1 == spec.size()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--column: \"", Av(spec), "\" is not FIELD=NAME (e.g. state=observation, or -=NAME to drop a column)"));
  }
  std::string field(TrimView(spec.substr(0, eq)));
  std::string name(TrimView(spec.substr(eq + 1)));
  static const char* const kFields[] = {"episode", "t",       "state",   "action",     "reward",
                                        "done",    "states",  "actions", "rewards", "terminated", "-"};
  const bool known = std::find(std::begin(kFields), std::end(kFields), field) != std::end(kFields) ||
                     field.rfind("state_", 0) == 0 || field.rfind("action_", 0) == 0;
  if (!known) {
    return absl::InvalidArgumentError(absl::StrCat(
        "--column: \"", field, "\" is not a crirl field (episode, t, state, action, reward, done, state_<i>, "
        "action_<i>, or - to drop)"));
  }
  return std::make_pair(field, name);
}

}  // namespace crirl::formats
