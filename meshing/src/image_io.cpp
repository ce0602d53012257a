// Voxel image readers (raw, MetaImage, NumPy; TIFF is in image_tiff.cpp), the extension
// dispatch, and the writers (raw, MetaImage, ParaView ImageData).
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "demfem/common/error.hpp"
#include "demfem/meshing/image.hpp"

namespace demfem::meshing {
namespace {

namespace fs = std::filesystem;

std::string lowercase(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(), [](unsigned char c) { return std::tolower(c); });
  return text;
}

std::string trim(const std::string& text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return "";
  return text.substr(first, text.find_last_not_of(" \t\r\n") - first + 1);
}

std::uint64_t size_of_file(const std::string& path) {
  std::error_code error;
  const fs::file_status status = fs::status(path, error);
  if (!fs::exists(status)) throw InputError(fmt::format("{}: no such file", path));
  if (!fs::is_regular_file(status)) throw InputError(fmt::format("{}: not a regular file", path));
  const std::uintmax_t size = fs::file_size(path, error);
  if (error) throw InputError(fmt::format("{}: cannot read ({})", path, error.message()));
  return size;
}

std::vector<std::uint8_t> read_bytes(const std::string& path, std::uint64_t offset, std::size_t count) {
  std::ifstream in(path, std::ios::binary);
  std::vector<std::uint8_t> bytes(count);
  in.seekg(static_cast<std::streamoff>(offset));
  in.read(reinterpret_cast<char*>(bytes.data()), static_cast<std::streamsize>(count));
  if (!in || static_cast<std::size_t>(in.gcount()) != count) throw InputError(fmt::format("{}: cannot read", path));
  return bytes;
}

/// Reads the uint8 voxels of dims that start at offset; the file must end exactly after them.
/// offset_name says what precedes the voxels ("HeaderSize", "the .npy header"), for the message.
std::vector<std::uint8_t> read_voxel_block(const std::string& path, std::uint64_t offset,
                                           const std::string& offset_name, const Dims& dims) {
  const std::size_t count = checked_voxel_count(dims, path);
  const std::uint64_t file_size = size_of_file(path);
  if (file_size != offset + count) {
    const std::string expected =
        offset == 0 ? fmt::format("nx*ny*nz = {}", count)
                    : fmt::format("{} {} + nx*ny*nz {} = {}", offset_name, offset, count, offset + count);
    throw InputError(
        fmt::format("{} has {} bytes, expected {} for dims {}", path, file_size, expected, to_string(dims)));
  }
  return read_bytes(path, offset, count);
}

// ---- MetaImage ---------------------------------------------------------------------------------

/// The "Key = Value" fields of a MetaImage header up to ElementDataFile (which ends the header),
/// keys lower-cased.
class MetaHeader {
 public:
  explicit MetaHeader(const std::string& path) : path_(path) {
    std::ifstream in(path);
    if (!in) throw InputError(fmt::format("{}: cannot open", path));
    std::string line;
    for (int line_number = 1; std::getline(in, line); ++line_number) {
      if (trim(line).empty()) continue;
      const auto equals = line.find('=');
      if (equals == std::string::npos)
        throw InputError(fmt::format("{}: line {} is not 'Key = Value' (not a MetaImage header?)", path, line_number));
      const std::string key = lowercase(trim(line.substr(0, equals)));
      fields_[key] = trim(line.substr(equals + 1));
      if (key == "elementdatafile") return;
    }
    throw InputError(fmt::format("{}: MetaImage header has no ElementDataFile", path));
  }

  bool has(const std::string& key) const { return fields_.count(lowercase(key)) > 0; }

  const std::string& text(const std::string& key) const {
    const auto it = fields_.find(lowercase(key));
    if (it == fields_.end()) throw InputError(fmt::format("{}: MetaImage header has no {}", path_, key));
    return it->second;
  }

  bool flag(const std::string& key, bool default_value) const {
    if (!has(key)) return default_value;
    const std::string value = lowercase(text(key));
    if (value == "true" || value == "1") return true;
    if (value == "false" || value == "0") return false;
    throw InputError(fmt::format("{}: {} = '{}' is neither True nor False", path_, key, text(key)));
  }

  template <typename Number>
  std::vector<Number> numbers(const std::string& key, std::size_t expected_count) const {
    std::istringstream in(text(key));
    std::vector<Number> values;
    for (Number value{}; in >> value;) values.push_back(value);
    if (!in.eof() || values.size() != expected_count)
      throw InputError(fmt::format("{}: {} = '{}' is not a list of {} numbers", path_, key, text(key), expected_count));
    return values;
  }

 private:
  std::string path_;
  std::map<std::string, std::string> fields_;
};

/// Isotropic spacing in metres, 0 for the MetaImage default 1 ("unknown"); anisotropic is an error.
double voxel_size_from_spacing(const std::string& path, const MetaHeader& header) {
  if (!header.has("ElementSpacing")) return 0.0;
  const auto spacing = header.numbers<double>("ElementSpacing", 3);
  const auto [smallest, largest] = std::minmax_element(spacing.begin(), spacing.end());
  if (!(*smallest > 0.0) || !std::isfinite(*largest))
    throw InputError(fmt::format("{}: ElementSpacing = '{}' must be positive", path, header.text("ElementSpacing")));
  constexpr double kRelativeTolerance = 1e-6;
  if (*largest - *smallest > kRelativeTolerance * *largest)
    throw InputError(fmt::format("{}: anisotropic ElementSpacing = '{}'; demfem needs cubic voxels (resample first)",
                                 path, header.text("ElementSpacing")));
  return spacing[0] == 1.0 ? 0.0 : spacing[0];
}

// ---- NumPy -------------------------------------------------------------------------------------

struct NpyHeader {
  std::string descr;
  bool fortran_order = false;
  std::vector<std::int64_t> shape;
};

/// Parses the Python dict literal of a .npy header: {'descr': '|u1', 'fortran_order': False,
/// 'shape': (nz, ny, nx), }.
class NpyHeaderParser {
 public:
  NpyHeaderParser(const std::string& path, const std::string& text) : path_(path), text_(text) {}

  NpyHeader parse() {
    NpyHeader header;
    bool has_descr = false, has_order = false, has_shape = false;
    expect('{');
    while (!accept('}')) {
      const std::string key = string_literal();
      expect(':');
      if (key == "descr") {
        header.descr = string_literal();
        has_descr = true;
      } else if (key == "fortran_order") {
        header.fortran_order = bool_literal();
        has_order = true;
      } else if (key == "shape") {
        header.shape = int_tuple();
        has_shape = true;
      } else {
        fail(fmt::format("unknown key '{}'", key));
      }
      if (!accept(',')) {
        expect('}');
        break;
      }
    }
    if (!has_descr || !has_order || !has_shape) fail("it needs 'descr', 'fortran_order' and 'shape'");
    return header;
  }

 private:
  [[noreturn]] void fail(const std::string& problem) const {
    throw InputError(fmt::format("{}: bad .npy header at character {}: {}", path_, position_, problem));
  }
  void skip_space() {
    while (position_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[position_]))) ++position_;
  }
  bool accept(char c) {
    skip_space();
    if (position_ < text_.size() && text_[position_] == c) {
      ++position_;
      return true;
    }
    return false;
  }
  void expect(char c) {
    if (!accept(c)) fail(fmt::format("expected '{}'", c));
  }
  std::string string_literal() {
    skip_space();
    const char quote = position_ < text_.size() ? text_[position_] : '\0';
    if (quote != '\'' && quote != '"') fail("expected a quoted string");
    const auto end = text_.find(quote, position_ + 1);
    if (end == std::string::npos) fail("unterminated string");
    std::string value = text_.substr(position_ + 1, end - position_ - 1);
    position_ = end + 1;
    return value;
  }
  bool bool_literal() {
    skip_space();
    for (const auto& [word, value] : {std::pair{"True", true}, std::pair{"False", false}})
      if (text_.compare(position_, std::char_traits<char>::length(word), word) == 0) {
        position_ += std::char_traits<char>::length(word);
        return value;
      }
    fail("expected True or False");
  }
  std::vector<std::int64_t> int_tuple() {
    expect('(');
    std::vector<std::int64_t> values;
    while (!accept(')')) {
      skip_space();
      std::size_t digits = 0;
      while (position_ + digits < text_.size() && std::isdigit(static_cast<unsigned char>(text_[position_ + digits])))
        ++digits;
      if (digits == 0 || digits > 18) fail("expected a dimension");
      values.push_back(std::stoll(text_.substr(position_, digits)));
      position_ += digits;
      if (!accept(',')) {
        expect(')');
        break;
      }
    }
    return values;
  }

  const std::string& path_;
  const std::string& text_;
  std::size_t position_ = 0;
};

std::uint32_t little_endian(const std::vector<std::uint8_t>& bytes, std::size_t first, std::size_t count) {
  std::uint32_t value = 0;
  for (std::size_t n = count; n-- > 0;) value = (value << 8) | bytes[first + n];
  return value;
}

// ---- writers -----------------------------------------------------------------------------------

void check_image(const VoxelImage& image) {
  if (image.data.size() != checked_voxel_count(image.dims, "image"))
    throw InputError(fmt::format("image has {} voxels, expected {} for dims {}", image.data.size(), image.size(),
                                 to_string(image.dims)));
}

std::ofstream open_output(const std::string& path) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError(fmt::format("{}: cannot write", path));
  return out;
}

void close_output(std::ofstream& out, const std::string& path) {
  out.close();
  if (!out) throw InputError(fmt::format("{}: cannot write", path));
}

void write_voxels(std::ofstream& out, const VoxelImage& image) {
  out.write(reinterpret_cast<const char*>(image.data.data()), static_cast<std::streamsize>(image.data.size()));
}

}  // namespace

std::string image_extension(const std::string& path) { return lowercase(fs::path(path).extension().string()); }

RawVolume read_raw(const std::string& path, const Dims& dims) {
  RawVolume volume;
  volume.values = read_voxel_block(path, 0, "", dims);
  volume.dims = dims;
  return volume;
}

RawVolume read_mhd(const std::string& path) {
  const MetaHeader header(path);
  if (header.has("NDims") && header.numbers<int>("NDims", 1)[0] != 3)
    throw InputError(fmt::format("{}: NDims = {}; only 3-D images are supported", path, header.text("NDims")));
  if (header.text("ElementType") != "MET_UCHAR")
    throw InputError(fmt::format("{}: unsupported element type {} (only MET_UCHAR, unsigned 8-bit, is supported)", path,
                                 header.text("ElementType")));
  if (header.has("ElementNumberOfChannels") && header.numbers<int>("ElementNumberOfChannels", 1)[0] != 1)
    throw InputError(fmt::format("{}: ElementNumberOfChannels = {}; only one channel is supported", path,
                                 header.text("ElementNumberOfChannels")));
  if (header.flag("CompressedData", false))
    throw InputError(fmt::format("{}: CompressedData = True is not supported; write the image uncompressed", path));
  if (!header.flag("BinaryData", true))
    throw InputError(fmt::format("{}: BinaryData = False (ASCII voxels) is not supported", path));

  const std::string& data_file = header.text("ElementDataFile");
  if (data_file == "LOCAL")
    throw InputError(fmt::format(
        "{}: ElementDataFile = LOCAL (voxels inside the header) is not supported; keep them in a separate .raw", path));
  if (data_file.rfind("LIST", 0) == 0 || data_file.find('%') != std::string::npos)
    throw InputError(fmt::format("{}: ElementDataFile = {}: file lists are not supported", path, data_file));

  const auto dim_size = header.numbers<std::int64_t>("DimSize", 3);
  const Dims dims{dim_size[0], dim_size[1], dim_size[2]};
  const std::string data_path = (fs::path(path).parent_path() / data_file).string();
  const std::size_t count = checked_voxel_count(dims, path);
  const std::int64_t header_size = header.has("HeaderSize") ? header.numbers<std::int64_t>("HeaderSize", 1)[0] : 0;
  if (header_size < -1)
    throw InputError(fmt::format("{}: HeaderSize = {} must be -1 or at least 0", path, header_size));
  // HeaderSize -1 means the voxels are the last nx*ny*nz bytes of the data file.
  const std::uint64_t file_size = size_of_file(data_path);
  const std::uint64_t offset = header_size >= 0 ? static_cast<std::uint64_t>(header_size)
                                                : file_size - std::min<std::uint64_t>(file_size, count);

  RawVolume volume;
  volume.values = read_voxel_block(data_path, offset, "HeaderSize", dims);
  volume.dims = dims;
  volume.voxel_size_m = voxel_size_from_spacing(path, header);
  return volume;
}

RawVolume read_npy(const std::string& path) {
  static const std::string kMagic = "\x93NUMPY";
  const std::uint64_t file_size = size_of_file(path);
  constexpr std::size_t kPreambleV1 = 10, kPreambleV2 = 12;  // magic, version, header length
  if (file_size < kPreambleV1) throw InputError(fmt::format("{}: not a .npy file (only {} bytes)", path, file_size));
  const std::vector<std::uint8_t> start = read_bytes(path, 0, std::min<std::uint64_t>(file_size, kPreambleV2));
  if (!std::equal(kMagic.begin(), kMagic.end(), start.begin(),
                  [](char expected, std::uint8_t byte) { return static_cast<std::uint8_t>(expected) == byte; }))
    throw InputError(fmt::format("{}: not a .npy file (bad magic bytes)", path));
  const int major = start[6];
  if (major < 1 || major > 3)
    throw InputError(fmt::format("{}: unsupported .npy format version {}.{}", path, major, int{start[7]}));
  const std::size_t preamble = major == 1 ? kPreambleV1 : kPreambleV2;
  if (start.size() < preamble) throw InputError(fmt::format("{}: truncated .npy header", path));
  const std::uint64_t header_length = little_endian(start, 8, preamble - 8);
  if (preamble + header_length > file_size) throw InputError(fmt::format("{}: truncated .npy header", path));
  const std::vector<std::uint8_t> header_bytes = read_bytes(path, preamble, header_length);
  const std::string header_text(header_bytes.begin(), header_bytes.end());
  const NpyHeader header = NpyHeaderParser(path, header_text).parse();

  const std::string type_code = header.descr.find_first_of("|<>=") == 0 ? header.descr.substr(1) : header.descr;
  const bool is_bool = type_code == "b1";
  if (type_code != "u1" && !is_bool)
    throw InputError(fmt::format("{}: unsupported element type '{}' (only uint8 '|u1' and bool '|b1' are supported)",
                                 path, header.descr));
  if (header.shape.size() != 3)
    throw InputError(
        fmt::format("{}: array has {} dimensions, expected 3 with shape (nz, ny, nx)", path, header.shape.size()));
  const Dims dims{header.shape[2], header.shape[1], header.shape[0]};
  std::vector<std::uint8_t> stored = read_voxel_block(path, preamble + header_length, "the .npy header", dims);
  if (is_bool)
    std::replace_if(
        stored.begin(), stored.end(), [](std::uint8_t v) { return v > 1; }, 1);

  RawVolume volume;
  volume.dims = dims;
  if (!header.fortran_order) {
    volume.values = std::move(stored);
    return volume;
  }
  // Fortran order: the first axis (z) is fastest in the file.
  const auto [nx, ny, nz] = dims;
  volume.values.resize(stored.size());
  std::size_t source = 0;
  for (std::int64_t i = 0; i < nx; ++i)
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t k = 0; k < nz; ++k)
        volume.values[static_cast<std::size_t>(i + nx * (j + ny * k))] = stored[source++];
  return volume;
}

RawVolume read_volume(const std::string& path, const std::optional<Dims>& dims) {
  std::error_code error;
  const fs::file_status status = fs::status(path, error);
  if (!fs::exists(status)) throw InputError(fmt::format("{}: no such file or folder", path));
  const std::string extension = image_extension(path);
  if (!fs::is_directory(status) && extension == ".raw") {
    if (!dims) throw InputError(fmt::format("{}: a headerless .raw image needs --dims NX NY NZ", path));
    return read_raw(path, *dims);
  }
  using Reader = RawVolume (*)(const std::string&);
  static const std::map<std::string, Reader> kReaders{
      {".mhd", read_mhd}, {".tif", read_tiff}, {".tiff", read_tiff}, {".npy", read_npy}};
  const auto reader = kReaders.find(extension);
  if (!fs::is_directory(status) && reader == kReaders.end())
    throw InputError(
        fmt::format("{}: unknown image format '{}' (expected .raw, .mhd, .tif, .tiff, .npy or a folder of .tif slices)",
                    path, extension));
  RawVolume volume = fs::is_directory(status) ? read_tiff_folder(path) : reader->second(path);
  if (dims && *dims != volume.dims)
    throw InputError(
        fmt::format("{}: the file has dims {} but --dims says {}", path, to_string(volume.dims), to_string(*dims)));
  return volume;
}

void write_raw(const std::string& path, const VoxelImage& image) {
  check_image(image);
  std::ofstream out = open_output(path);
  write_voxels(out, image);
  close_output(out, path);
}

void write_mhd(const std::string& path, const VoxelImage& image) {
  if (image_extension(path) != ".mhd") throw InputError(fmt::format("{}: a MetaImage header must end in .mhd", path));
  const fs::path raw_path = fs::path(path).replace_extension(".raw");
  write_raw(raw_path.string(), image);
  const double spacing = image.voxel_size_m > 0.0 ? image.voxel_size_m : 1.0;
  std::ofstream out = open_output(path);
  out << "ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\nCompressedData = False\n"
      << fmt::format("DimSize = {} {} {}\n", image.nx(), image.ny(), image.nz())
      << fmt::format("ElementSpacing = {0} {0} {0}\n", spacing) << "ElementType = MET_UCHAR\n"
      << "ElementDataFile = " << raw_path.filename().string() << "\n";
  close_output(out, path);
}

void write_vti(const std::string& path, const VoxelImage& image) {
  check_image(image);
  const std::string extent = fmt::format("0 {} 0 {} 0 {}", image.nx(), image.ny(), image.nz());
  std::ofstream out = open_output(path);
  out << R"(<?xml version="1.0"?>)"
      << "\n"
      << R"(<VTKFile type="ImageData" version="1.0" byte_order="LittleEndian" header_type="UInt64">)"
      << "\n"
      << fmt::format(R"(<ImageData WholeExtent="{}" Origin="0 0 0" Spacing="1 1 1">)", extent) << "\n"
      << "<FieldData>\n"
      << fmt::format(
             R"(<DataArray type="Float64" Name="voxel_size_m" NumberOfTuples="1" format="ascii">{}</DataArray>)",
             image.voxel_size_m)
      << "\n</FieldData>\n"
      << fmt::format(R"(<Piece Extent="{}">)", extent) << "\n"
      << R"(<CellData Scalars="solid">)"
      << "\n"
      << R"(<DataArray type="UInt8" Name="solid" NumberOfComponents="1" format="appended" offset="0"/>)"
      << "\n"
      << "</CellData>\n</Piece>\n</ImageData>\n"
      << R"(<AppendedData encoding="raw">)"
      << "\n_";
  const std::uint64_t byte_count = image.data.size();
  out.write(reinterpret_cast<const char*>(&byte_count), sizeof byte_count);
  write_voxels(out, image);
  out << "\n</AppendedData>\n</VTKFile>\n";
  close_output(out, path);
}

void write_image(const std::string& path, const VoxelImage& image) {
  using Writer = void (*)(const std::string&, const VoxelImage&);
  static const std::map<std::string, Writer> kWriters{{".raw", write_raw}, {".mhd", write_mhd}, {".vti", write_vti}};
  const auto writer = kWriters.find(image_extension(path));
  if (writer == kWriters.end())
    throw InputError(
        fmt::format("{}: unknown output format '{}' (expected .raw, .mhd or .vti)", path, image_extension(path)));
  writer->second(path, image);
}

}  // namespace demfem::meshing
