#include <facesynth/errors.h>
#include <facesynth/file_io.h>
#include <facesynth/image_io.h>
#include <facesynth/model_file.h>

#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <iterator>
#include <fstream>
#include <istream>
#include <limits>
#include <string>
#include <vector>

namespace facesynth {
namespace fs = std::filesystem;
namespace {

static_assert(sizeof(float) == 4 && sizeof(double) == 8, "IEEE floats expected");
constexpr char kMagic[16] = {'F', 'A', 'C', 'E', 'S', 'Y', 'N', 'T', 'H', '-', 'M', 'O', 'D', 'E', 'L', '\n'};
constexpr uint64_t kHeaderBytes = 64, kTableEntryBytes = 32;
enum SectionKind : uint32_t { kModel = 1, kNeutral = 2, kMask = 3, kSegmentation = 4, kPrototype = 5 };

bool little_endian() {
  const uint16_t probe = 1;
  unsigned char first;
  std::memcpy(&first, &probe, 1);
  return first == 1;
}

// Fuzzing builds accept bad checksums so the fuzzer reaches the section parsers behind them (any mutation of
// a real file breaks a CRC); every other check still applies. Never set in a product build.
#ifdef FACESYNTH_FUZZING_IGNORE_CHECKSUMS
constexpr bool kVerifyChecksums = false;
#else
constexpr bool kVerifyChecksums = true;
#endif

uint32_t crc32_of(const std::string& bytes) {
  uLong crc = crc32(0L, Z_NULL, 0);
  for (size_t done = 0; done < bytes.size();) {  // zlib takes 32-bit lengths
    const uInt chunk = static_cast<uInt>(std::min<size_t>(bytes.size() - done, 1u << 30));
    crc = crc32(crc, reinterpret_cast<const Bytef*>(bytes.data() + done), chunk);
    done += chunk;
  }
  return static_cast<uint32_t>(crc);
}

// --- writing ---------------------------------------------------------------------------------------------------

class Writer {
 public:
  template <typename T>
  void put(T value) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&value), sizeof value);
  }
  void put_string(const std::string& text) {
    put<uint32_t>(static_cast<uint32_t>(text.size()));
    bytes_ += text;
  }
  void put_points(const Points& points) {
    put<uint32_t>(static_cast<uint32_t>(points.rows()));
    for (Eigen::Index i = 0; i < points.rows(); ++i) put(points(i, 0)), put(points(i, 1));
  }
  // A matrix: u32 rows, u32 cols, u32 type, then its bytes row by row.
  void put_mat(const cv::Mat& mat) {
    put<uint32_t>(static_cast<uint32_t>(mat.rows));
    put<uint32_t>(static_cast<uint32_t>(mat.cols));
    put<uint32_t>(static_cast<uint32_t>(mat.type()));
    const size_t row_bytes = mat.cols * mat.elemSize();
    for (int r = 0; r < mat.rows; ++r) bytes_.append(reinterpret_cast<const char*>(mat.ptr(r)), row_bytes);
  }
  std::string& bytes() { return bytes_; }

 private:
  std::string bytes_;
};

struct Section {
  uint32_t kind, index;
  std::string bytes;
};

// The model section: sizes, layout, points and their names, the analysis options, kind and seams.
std::string encode_model_section(const Model& model) {
  Writer w;
  w.put<int32_t>(model.image_size.width);
  w.put<int32_t>(model.image_size.height);
  w.put<int32_t>(model.channels);
  w.put<int32_t>(model.source_depth);
  w.put<int32_t>(model.layout.levels);
  w.put<int32_t>(model.layout.orientations);
  w.put<int32_t>(model.grid);
  w.put<int32_t>(model.neutral_index);
  w.put<uint32_t>(static_cast<uint32_t>(model.prototypes.size()));
  w.put<int64_t>(model.prototype_bytes);
  w.put_points(model.neutral_points);
  w.put<uint32_t>(static_cast<uint32_t>(model.point_names.size()));
  for (const auto& name : model.point_names) w.put_string(name);
  w.put<uint32_t>(static_cast<uint32_t>(model.symmetric_pairs.size()));
  for (const auto& [i, j] : model.symmetric_pairs) w.put<int32_t>(i), w.put<int32_t>(j);
  const AnalysisOptions& o = model.options;  // recorded for `info` and reproducibility
  w.put<int32_t>(o.alignment.border_anchors_per_side);
  w.put<double>(o.alignment.merge_fraction);
  w.put<int32_t>(o.alignment.equalize_colours ? 1 : 0);
  w.put<int32_t>(o.alignment.warp.grid_step);
  w.put<int32_t>(o.segmentation.regions.value_or(0));
  w.put<int32_t>(o.segmentation.min_regions);
  w.put<int32_t>(o.segmentation.max_regions);
  w.put<double>(o.segmentation.k1);
  w.put<double>(o.segmentation.k2);
  w.put<uint32_t>(o.segmentation.seed);
  w.put<int32_t>(o.mirror_for_segmentation ? 1 : 0);
  w.put<int32_t>(model.kind == ModelKind::uv_map ? 1 : 0);  // since version 3
  if (model.kind == ModelKind::uv_map) {  // since version 4: the seams
    w.put<uint32_t>(static_cast<uint32_t>(model.seams.rows()));
    for (Eigen::Index i = 0; i < model.seams.rows(); ++i)
      for (int d = 0; d < 8; ++d) w.put<double>(model.seams(i, d));
  }
  return std::move(w.bytes());
}

std::vector<Section> encode(const Model& model) {
  std::vector<Section> sections;
  sections.push_back({kModel, 0, encode_model_section(model)});
  {
    Writer w;
    w.put_mat(model.neutral_image);
    sections.push_back({kNeutral, 0, std::move(w.bytes())});
  }
  {
    Writer w;
    w.put_mat(model.face_mask);
    sections.push_back({kMask, 0, std::move(w.bytes())});
  }
  {
    Writer w;
    const Segmentation& s = model.segmentation;
    w.put<int32_t>(s.region_count);
    w.put<double>(s.mean_within_correlation);
    w.put_mat(s.cell_labels);
    for (const auto& points : s.region_points) {
      w.put<uint32_t>(static_cast<uint32_t>(points.size()));
      for (int p : points) w.put<int32_t>(p);
    }
    w.put<uint32_t>(static_cast<uint32_t>(s.criterion.size()));
    for (const auto& [n, value] : s.criterion) w.put<int32_t>(n), w.put<double>(value);
    sections.push_back({kSegmentation, 0, std::move(w.bytes())});
  }
  for (size_t i = 0; i < model.prototypes.size(); ++i) {
    const ModelPrototype& p = model.prototypes[i];
    Writer w;
    w.put_string(p.name);
    w.put_points(p.points);
    w.put_points(p.aligned_points);
    for (int r = 0; r < 2; ++r)
      for (int c = 0; c < 3; ++c) w.put<double>(p.head_pose(r, c));
    for (const cv::Mat& layer : p.layers) w.put_mat(layer);
    for (const cv::Mat& plane : p.chroma) w.put_mat(plane);
    for (const cv::Mat& sigma : p.sigma) w.put_mat(sigma);
    if (model.kind == ModelKind::uv_map) {  // since version 3: the feature vertices' positions
      for (Eigen::Index i = 0; i < p.positions.rows(); ++i)
        for (int d = 0; d < 3; ++d) w.put<double>(p.positions(i, d));
    }
    sections.push_back({kPrototype, static_cast<uint32_t>(i), std::move(w.bytes())});
  }
  return sections;
}

// --- reading ---------------------------------------------------------------------------------------------------

// Bounded reads from one section's bytes: running past the end is a format error, never undefined behaviour.
class Reader {
 public:
  Reader(const std::string& bytes, const fs::path& path, const std::string& section)
      : bytes_(bytes), path_(path), section_(section) {}

  template <typename T>
  T get() {
    need(sizeof(T));
    T value;
    std::memcpy(&value, bytes_.data() + at_, sizeof value);
    at_ += sizeof value;
    return value;
  }
  uint32_t get_count(uint32_t limit, const char* what) {
    const uint32_t count = get<uint32_t>();
    if (count > limit) fail(std::string(what) + " count " + std::to_string(count) + " exceeds " + std::to_string(limit));
    return count;
  }
  int get_int(int low, int high, const char* what) {
    const int32_t value = get<int32_t>();
    if (value < low || value > high)
      fail(std::string(what) + " " + std::to_string(value) + " outside [" + std::to_string(low) + ", " +
           std::to_string(high) + "]");
    return value;
  }
  double get_finite(const char* what) {
    const double value = get<double>();
    if (!std::isfinite(value)) fail(std::string(what) + " is not finite");
    return value;
  }
  std::string get_string(uint32_t limit) {
    const uint32_t size = get_count(limit, "string length");
    need(size);
    std::string text = bytes_.substr(at_, size);
    at_ += size;
    return text;
  }
  Points get_points(int expected, const char* what) {
    const uint32_t count = get_count(kMaxPointCount, what);
    if (expected >= 0 && count != uint32_t(expected))
      fail(std::string(what) + ": " + std::to_string(count) + " points, expected " + std::to_string(expected));
    Points points(count, 2);
    for (uint32_t i = 0; i < count; ++i) points(i, 0) = get_finite(what), points(i, 1) = get_finite(what);
    return points;
  }
  cv::Mat get_mat(cv::Size size, int type, const char* what) {
    const uint32_t rows = get<uint32_t>(), cols = get<uint32_t>(), stored_type = get<uint32_t>();
    if (int64_t(rows) != size.height || int64_t(cols) != size.width || int(stored_type) != type)
      fail(std::string(what) + ": array is " + std::to_string(cols) + " by " + std::to_string(rows) + " of type " +
           std::to_string(stored_type) + ", expected " + std::to_string(size.width) + " by " +
           std::to_string(size.height) + " of type " + std::to_string(type));
    cv::Mat mat(size, type);
    const size_t count = mat.total() * mat.elemSize();
    need(count);
    std::memcpy(mat.data, bytes_.data() + at_, count);
    at_ += count;
    return mat;
  }
  void finish() {
    if (at_ != bytes_.size()) fail(std::to_string(bytes_.size() - at_) + " unexpected trailing bytes");
  }
  [[noreturn]] void fail(const std::string& problem) const {
    throw FileError(path_, "corrupt model file (" + section_ + " section): " + problem);
  }
  void need(size_t count) const {
    if (count > bytes_.size() - at_) fail("ends early");
  }

 private:
  const std::string& bytes_;
  fs::path path_;
  std::string section_;
  size_t at_ = 0;
};

struct TableEntry {
  uint32_t kind, index;
  uint64_t offset, bytes;
  uint32_t crc;
};

}  // namespace

void save_model(const Model& model, const fs::path& path) {
  if (!little_endian()) throw std::runtime_error("model files are little-endian; this machine is not");
  std::vector<Section> sections = encode(model);
  std::string table;
  uint64_t offset = kHeaderBytes + kTableEntryBytes * sections.size();
  for (const Section& s : sections) {
    Writer entry;
    entry.put<uint32_t>(s.kind);
    entry.put<uint32_t>(s.index);
    entry.put<uint64_t>(offset);
    entry.put<uint64_t>(s.bytes.size());
    entry.put<uint32_t>(crc32_of(s.bytes));
    entry.put<uint32_t>(0);
    table += entry.bytes();
    offset += s.bytes.size();
  }
  Writer header;
  header.bytes().append(kMagic, sizeof kMagic);
  header.put<uint32_t>(kModelFormatVersion);
  header.put<uint32_t>(kHeaderBytes);
  header.put<uint64_t>(sections.size());
  header.put<uint64_t>(offset);
  header.put<uint32_t>(crc32_of(table));
  header.bytes().resize(kHeaderBytes, '\0');
  write_atomically(path, [&](const fs::path& temporary) {
    std::ofstream stream(temporary, std::ios::binary | std::ios::trunc);
    if (!stream) throw FileError(path, "cannot create the file");
    stream.write(header.bytes().data(), std::streamsize(header.bytes().size()));
    stream.write(table.data(), std::streamsize(table.size()));
    for (const Section& s : sections) stream.write(s.bytes.data(), std::streamsize(s.bytes.size()));
    stream.close();
    if (!stream) throw FileError(path, "write failed (disk full?)");
  });
}

Model load_model(const fs::path& path) {
  std::error_code error;
  if (!fs::is_regular_file(path, error)) throw FileError(path, fs::exists(path) ? "not a regular file" : "no such file");
  const uint64_t actual_size = fs::file_size(path, error);
  if (error) throw FileError(path, "cannot read its size");
  std::ifstream stream(path, std::ios::binary);
  if (!stream) throw FileError(path, "cannot open");
  return read_model(stream, actual_size, path);
}

namespace {

// The header and the section table, checked: each section's place, kind and checksum.
class SectionReader {
 public:
  SectionReader(std::istream& stream, uint64_t actual_size, const fs::path& path) : stream_(stream), path_(path) {
    std::string header(kHeaderBytes, '\0');
    stream.read(header.data(), std::streamsize(kHeaderBytes));
    if (stream.gcount() != std::streamsize(kHeaderBytes) || std::memcmp(header.data(), kMagic, sizeof kMagic) != 0)
      throw FileError(path, "not a facesynth model file");
    Reader head(header, path, "header");
    head.get<uint64_t>(), head.get<uint64_t>();  // magic
    check_version(head.get<uint32_t>(), head);
    if (head.get<uint32_t>() != kHeaderBytes) head.fail("unexpected header size");
    const uint64_t section_count = head.get<uint64_t>();
    const uint64_t file_size = head.get<uint64_t>();
    const uint32_t table_crc = head.get<uint32_t>();
    if (file_size != actual_size)
      throw FileError(path, "truncated or padded model file: header says " + std::to_string(file_size) +
                                " bytes, the file has " + std::to_string(actual_size));
    if (section_count < 4 || section_count > 4 + uint64_t(kMaxPrototypes)) head.fail("implausible section count");
    std::string table(kTableEntryBytes * section_count, '\0');
    stream.read(table.data(), std::streamsize(table.size()));
    if (stream.gcount() != std::streamsize(table.size())) head.fail("section table ends early");
    if (kVerifyChecksums && crc32_of(table) != table_crc)
      throw FileError(path, "corrupt model file: section table checksum mismatch");
    read_table(table, section_count, file_size);
  }

  size_t count() const { return entries_.size(); }
  uint32_t index(size_t i) const { return entries_[i].index; }

  // Section i's bytes, which must be of `kind`.
  std::string bytes(size_t i, uint32_t kind, const char* name) {
    const TableEntry& e = entries_[i];
    if (e.kind != kind) throw FileError(path_, std::string("corrupt model file: expected the ") + name + " section");
    std::string bytes(static_cast<size_t>(e.bytes), '\0');
    stream_.seekg(std::streamoff(e.offset));
    stream_.read(bytes.data(), std::streamsize(bytes.size()));
    if (stream_.gcount() != std::streamsize(bytes.size())) throw FileError(path_, "read failed");
    if (kVerifyChecksums && crc32_of(bytes) != e.crc)
      throw FileError(path_, std::string("corrupt model file: ") + name + " section checksum mismatch");
    return bytes;
  }

 private:
  void check_version(uint32_t version, Reader& head) const {
    if (version > kModelFormatVersion)
      throw FileError(path_, "model format version " + std::to_string(version) + " is newer than this facesynth (" +
                                 std::to_string(kModelFormatVersion) + "); upgrade facesynth");
    if (version == 0) head.fail("format version 0");
    if (version == kModelFormatVersion) return;
    // What each version added (model_file.h), so the message says what the old file lacks.
    static const char* const kAdded[] = {"", "", "colour kept as luminance and half-size chroma",
                                         "the model's kind and UV maps' feature-vertex positions", "UV maps' seams"};
    static_assert(std::size(kAdded) == kModelFormatVersion + 1, "a format version without its note");
    std::string added;
    for (unsigned v = version + 1; v <= kModelFormatVersion; ++v) added += std::string(added.empty() ? "" : "; ") + kAdded[v];
    throw FileError(path_, "model format version " + std::to_string(version) + " predates this facesynth's (" +
                               std::to_string(kModelFormatVersion) + ": " + added + "); analyse the prototypes again");
  }

  void read_table(const std::string& table, uint64_t section_count, uint64_t file_size) {
    Reader rows(table, path_, "section table");
    uint64_t expected_offset = kHeaderBytes + table.size();
    for (uint64_t i = 0; i < section_count; ++i) {
      TableEntry e{rows.get<uint32_t>(), rows.get<uint32_t>(), rows.get<uint64_t>(), rows.get<uint64_t>(),
                   rows.get<uint32_t>()};
      rows.get<uint32_t>();
      // Sections are contiguous and in order, so none overlaps another or the header, and all lie in the file.
      if (e.offset != expected_offset || e.bytes > file_size - e.offset) rows.fail("section " + std::to_string(i) + " out of bounds");
      expected_offset += e.bytes;
      entries_.push_back(e);
    }
    if (expected_offset != file_size) rows.fail("sections do not cover the file");
  }

  std::istream& stream_;
  const fs::path& path_;
  std::vector<TableEntry> entries_;
};

// The analysis options the model section keeps (the rest are the layout's and the grid's).
void read_analysis_options(Reader& r, Model& model) {
  AnalysisOptions& o = model.options;
  o.levels = model.layout.levels;
  o.orientations = model.layout.orientations;
  o.segmentation.grid = model.grid;
  o.alignment.border_anchors_per_side = r.get_int(2, 1 << 16, "border anchors");
  o.alignment.merge_fraction = r.get_finite("merge fraction");
  o.alignment.equalize_colours = r.get_int(0, 1, "equalize flag") == 1;
  o.alignment.warp.grid_step = r.get_int(1, 64, "warp grid step");
  const int fixed_regions = r.get_int(0, model.grid * model.grid, "fixed region count");
  if (fixed_regions > 0) o.segmentation.regions = fixed_regions;
  o.segmentation.min_regions = r.get_int(1, 1 << 16, "min regions");
  o.segmentation.max_regions = r.get_int(1, 1 << 16, "max regions");
  o.segmentation.k1 = r.get_finite("k1");
  o.segmentation.k2 = r.get_finite("k2");
  o.segmentation.seed = r.get<uint32_t>();
  o.mirror_for_segmentation = r.get_int(0, 1, "mirror flag") == 1;
}

// The model section: sizes, layout, points and their names, options, kind and seams. Returns the prototype count.
uint32_t read_model_section(Reader& r, Model& model) {
  const int width = r.get_int(1, 1 << 16, "width"), height = r.get_int(1, 1 << 16, "height");
  if (int64_t(width) * height > kMaxImagePixels) r.fail("image too large");
  model.image_size = {width, height};
  model.channels = r.get<int32_t>();
  if (model.channels != 1 && model.channels != 3) r.fail("channels must be 1 or 3");
  model.source_depth = r.get<int32_t>();
  if (model.source_depth != CV_8U && model.source_depth != CV_16U && model.source_depth != CV_32F) r.fail("bad depth");
  model.layout = {model.image_size, r.get_int(1, 16, "levels"), r.get_int(1, 16, "orientations")};
  try {
    model.layout.validate();
  } catch (const InvalidArgument& invalid) {
    r.fail(invalid.what());
  }
  model.grid = r.get_int(2, std::min(width, height), "grid");
  model.neutral_index = r.get_int(0, kMaxPrototypes - 1, "neutral index");
  const uint32_t prototype_count = r.get_count(kMaxPrototypes, "prototype");
  if (prototype_count < 2 || uint32_t(model.neutral_index) >= prototype_count) r.fail("bad prototype count or neutral");
  model.prototype_bytes = r.get<int64_t>();
  if (model.prototype_bytes < 1) r.fail("bad prototype byte count");
  model.neutral_points = r.get_points(-1, "neutral points");
  const uint32_t names = r.get_count(uint32_t(model.point_count()), "point name");
  for (uint32_t i = 0; i < names; ++i) model.point_names.push_back(r.get_string(4096));
  const uint32_t pairs = r.get_count(uint32_t(model.point_count()), "symmetric pair");
  for (uint32_t i = 0; i < pairs; ++i) {
    const int a = r.get_int(0, model.point_count() - 1, "pair index");
    const int b = r.get_int(0, model.point_count() - 1, "pair index");
    model.symmetric_pairs.emplace_back(a, b);
  }
  read_analysis_options(r, model);
  model.kind = r.get_int(0, 1, "model kind") == 1 ? ModelKind::uv_map : ModelKind::photo;
  if (model.kind == ModelKind::uv_map) {
    const uint32_t seams = r.get_count(1u << 20, "seam");
    r.need(size_t(seams) * 8 * sizeof(double));  // before allocating for them
    model.seams.resize(seams, 8);
    for (uint32_t i = 0; i < seams; ++i)
      for (int d = 0; d < 8; ++d) {
        const double value = r.get_finite("seam UV");
        if (value < 0 || value > 1) r.fail("a seam UV outside [0, 1]");
        model.seams(i, d) = value;
      }
  }
  r.finish();
  return prototype_count;
}

void read_segmentation_section(Reader& r, Model& model) {
  Segmentation& s = model.segmentation;
  s.grid = model.grid;
  s.image_size = model.image_size;
  s.region_count = r.get_int(1, model.grid * model.grid, "region count");
  s.mean_within_correlation = r.get_finite("correlation");
  s.cell_labels = r.get_mat({model.grid, model.grid}, CV_32SC1, "cell labels");
  for (int i = 0; i < model.grid * model.grid; ++i)
    if (s.cell_labels.at<int>(i) < -1 || s.cell_labels.at<int>(i) >= s.region_count) r.fail("cell label out of range");
  s.region_points.resize(size_t(s.region_count));
  for (auto& points : s.region_points) {
    const uint32_t count = r.get_count(uint32_t(model.point_count()), "region point");
    for (uint32_t i = 0; i < count; ++i) points.push_back(r.get_int(0, model.point_count() - 1, "region point"));
  }
  const uint32_t tried = r.get_count(1 << 16, "criterion");
  for (uint32_t i = 0; i < tried; ++i) {
    const int n = r.get<int32_t>();
    s.criterion.emplace_back(n, r.get_finite("criterion"));
  }
  r.finish();
}

void read_prototype_section(Reader& r, const Model& model, ModelPrototype& p) {
  const int layers = model.layout.layer_count(), subbands = model.layout.subband_count();
  p.name = r.get_string(4096);
  p.points = r.get_points(model.point_count(), "points");
  p.aligned_points = r.get_points(model.point_count(), "aligned points");
  for (int row = 0; row < 2; ++row)
    for (int col = 0; col < 3; ++col) p.head_pose(row, col) = r.get_finite("head pose");
  for (int g = 0; g < layers; ++g)
    for (int c = 0; c < model.layer_planes(); ++c)
      p.layers.push_back(r.get_mat(model.layout.layer_size(g), CV_16FC1, "layer"));
  if (model.channels == 3 && model.layer_planes() == 1)
    for (int k = 0; k < 2; ++k) p.chroma.push_back(r.get_mat(chroma_size(model.image_size), CV_16FC1, "chroma"));
  for (int f = 0; f + 1 < subbands; ++f) p.sigma.push_back(r.get_mat({model.grid, model.grid}, CV_32FC1, "statistics"));
  if (model.kind == ModelKind::uv_map) {
    p.positions.resize(model.point_count(), 3);
    for (int k = 0; k < model.point_count(); ++k)
      for (int d = 0; d < 3; ++d) p.positions(k, d) = r.get_finite("feature position");
  }
  r.finish();
}

}  // namespace

Model read_model(std::istream& stream, uint64_t actual_size, const fs::path& path) {
  if (!little_endian()) throw std::runtime_error("model files are little-endian; this machine is not");
  SectionReader sections(stream, actual_size, path);
  Model model;
  {
    const std::string bytes = sections.bytes(0, kModel, "model");
    Reader r(bytes, path, "model");
    const uint32_t prototype_count = read_model_section(r, model);
    if (sections.count() != 4 + prototype_count) r.fail("section count does not match the prototype count");
    model.prototypes.resize(prototype_count);
  }
  {
    const std::string bytes = sections.bytes(1, kNeutral, "neutral image");
    Reader r(bytes, path, "neutral image");
    model.neutral_image = r.get_mat(model.image_size, CV_16FC(model.channels), "neutral image");
    r.finish();
  }
  {
    const std::string bytes = sections.bytes(2, kMask, "face mask");
    Reader r(bytes, path, "face mask");
    model.face_mask = r.get_mat(model.image_size, CV_8UC1, "face mask");
    r.finish();
  }
  {
    const std::string bytes = sections.bytes(3, kSegmentation, "segmentation");
    Reader r(bytes, path, "segmentation");
    read_segmentation_section(r, model);
  }
  for (size_t i = 0; i < model.prototypes.size(); ++i) {
    if (sections.index(4 + i) != i) throw FileError(path, "corrupt model file: prototype sections out of order");
    const std::string bytes = sections.bytes(4 + i, kPrototype, "prototype");
    Reader r(bytes, path, "prototype " + std::to_string(i));
    read_prototype_section(r, model, model.prototypes[i]);
  }
  return model;
}

}  // namespace facesynth
