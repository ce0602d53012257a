// TIFF stacks with libtiff: a multi-page file or a folder of slices. libtiff's messages go to a
// per-file handler (never to stderr) and become the text of the InputError.
#include <fmt/format.h>
#include <tiffio.h>

#include <algorithm>
#include <cctype>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "demfem/common/error.hpp"
#include "demfem/meshing/image.hpp"

namespace demfem::meshing {
namespace {

namespace fs = std::filesystem;

int keep_first_error(TIFF*, void* user_data, const char* module, const char* format, va_list args) {
  auto& first_error = *static_cast<std::string*>(user_data);
  if (first_error.empty()) {
    char message[512];
    std::vsnprintf(message, sizeof message, format, args);
    first_error = module ? fmt::format("{}: {}", module, message) : std::string(message);
    std::replace(first_error.begin(), first_error.end(), '\n', ' ');
  }
  return 1;  // handled: libtiff's global (stderr) handlers are not called
}

int ignore_warning(TIFF*, void*, const char*, const char*, va_list) { return 1; }

/// One open TIFF file whose libtiff errors are collected instead of printed.
class TiffFile {
 public:
  explicit TiffFile(const std::string& path) : path_(path) {
    const std::unique_ptr<TIFFOpenOptions, void (*)(TIFFOpenOptions*)> options(TIFFOpenOptionsAlloc(),
                                                                               TIFFOpenOptionsFree);
    TIFFOpenOptionsSetErrorHandlerExtR(options.get(), keep_first_error, &first_error_);
    TIFFOpenOptionsSetWarningHandlerExtR(options.get(), ignore_warning, nullptr);
    tiff_.reset(TIFFOpenExt(path.c_str(), "r", options.get()));
    if (!tiff_) fail("cannot open as TIFF");
  }

  TIFF* get() const { return tiff_.get(); }
  const std::string& path() const { return path_; }
  bool had_error() const { return !first_error_.empty(); }

  [[noreturn]] void fail(const std::string& problem) const {
    if (first_error_.empty()) throw InputError(fmt::format("{}: {}", path_, problem));
    const std::string path_prefix = path_ + ": ";  // libtiff often names the file as the module
    const bool named = first_error_.compare(0, path_prefix.size(), path_prefix) == 0;
    throw InputError(fmt::format("{}: {} ({})", path_, problem, first_error_.substr(named ? path_prefix.size() : 0)));
  }

 private:
  struct Closer {
    void operator()(TIFF* tiff) const { TIFFClose(tiff); }
  };
  std::string path_;
  std::string first_error_;  // must outlive tiff_: libtiff writes into it until TIFFClose
  std::unique_ptr<TIFF, Closer> tiff_;
};

template <typename Value>
Value tag_value(const TiffFile& file, ttag_t tag, const char* tag_name, int page) {
  Value value{};
  if (TIFFGetFieldDefaulted(file.get(), tag, &value) != 1)
    file.fail(fmt::format("page {} has no {} tag", page, tag_name));
  return value;
}

/// Expands count samples of one row (8-bit, or 1-bit packed most significant bit first) to bytes.
void unpack_row(const std::uint8_t* row, std::uint16_t bits_per_sample, std::size_t count, std::uint8_t* values) {
  if (bits_per_sample == 8) {
    std::copy(row, row + count, values);
    return;
  }
  for (std::size_t n = 0; n < count; ++n) values[n] = (row[n / 8] >> (7 - n % 8)) & 1;
}

/// Appends the current page of file to volume as slice z = volume.dims[2]; the first slice fixes nx, ny.
void append_page(const TiffFile& file, int page, RawVolume& volume) {
  TIFF* tiff = file.get();
  const auto width = tag_value<std::uint32_t>(file, TIFFTAG_IMAGEWIDTH, "ImageWidth", page);
  const auto height = tag_value<std::uint32_t>(file, TIFFTAG_IMAGELENGTH, "ImageLength", page);
  const auto samples = tag_value<std::uint16_t>(file, TIFFTAG_SAMPLESPERPIXEL, "SamplesPerPixel", page);
  const auto bits = tag_value<std::uint16_t>(file, TIFFTAG_BITSPERSAMPLE, "BitsPerSample", page);
  const auto format = tag_value<std::uint16_t>(file, TIFFTAG_SAMPLEFORMAT, "SampleFormat", page);
  if (samples != 1)
    file.fail(
        fmt::format("page {} has {} samples per pixel; only single-channel (greyscale or bilevel) images are "
                    "supported",
                    page, samples));
  if (bits != 8 && bits != 1)
    file.fail(fmt::format("page {} has {} bits per sample; only 8-bit greyscale and 1-bit bilevel are supported", page,
                          bits));
  if (format != SAMPLEFORMAT_UINT && format != SAMPLEFORMAT_VOID)
    file.fail(fmt::format("page {} has signed or floating-point samples; only unsigned integers are supported", page));
  if (volume.dims[2] == 0) {
    volume.dims[0] = width;
    volume.dims[1] = height;
  } else if (width != volume.dims[0] || height != volume.dims[1]) {
    file.fail(fmt::format("page {} is {} x {} pixels but the first slice is {} x {}", page, width, height,
                          volume.dims[0], volume.dims[1]));
  }

  if (TIFFIsTiled(tiff)) {
    const auto tile_width = tag_value<std::uint32_t>(file, TIFFTAG_TILEWIDTH, "TileWidth", page);
    const auto tile_height = tag_value<std::uint32_t>(file, TIFFTAG_TILELENGTH, "TileLength", page);
    std::vector<std::uint8_t> tile(static_cast<std::size_t>(TIFFTileSize64(tiff)));
    const auto tile_row_bytes = static_cast<std::size_t>(TIFFTileRowSize64(tiff));
    if (tile.empty() || tile_width == 0 || tile_height == 0) file.fail(fmt::format("page {} has bad tiles", page));
    for (std::uint32_t y0 = 0; y0 < height; y0 += tile_height) {
      const std::uint32_t band_rows = std::min(tile_height, height - y0);
      const std::size_t band_start = volume.values.size();
      volume.values.resize(band_start + std::size_t{band_rows} * width);
      for (std::uint32_t x0 = 0; x0 < width; x0 += tile_width) {
        if (TIFFReadTile(tiff, tile.data(), x0, y0, 0, 0) < 0)
          file.fail(fmt::format("page {} is corrupt or truncated at the tile ({}, {})", page, x0, y0));
        const std::uint32_t columns = std::min(tile_width, width - x0);
        for (std::uint32_t r = 0; r < band_rows; ++r)
          unpack_row(tile.data() + r * tile_row_bytes, bits, columns,
                     volume.values.data() + band_start + std::size_t{r} * width + x0);
      }
    }
  } else {
    std::vector<std::uint8_t> row(static_cast<std::size_t>(TIFFScanlineSize64(tiff)));
    if (row.empty()) file.fail(fmt::format("page {} has bad scanlines", page));
    for (std::uint32_t y = 0; y < height; ++y) {
      if (TIFFReadScanline(tiff, row.data(), y, 0) < 0)
        file.fail(fmt::format("page {} is corrupt or truncated at row {}", page, y));
      volume.values.resize(volume.values.size() + width);
      unpack_row(row.data(), bits, width, volume.values.data() + volume.values.size() - width);
    }
  }
  ++volume.dims[2];
}

/// Appends every page of the TIFF at path to volume.
void append_tiff(const std::string& path, RawVolume& volume) {
  const TiffFile file(path);
  for (int page = 1;; ++page) {
    append_page(file, page, volume);
    if (!TIFFReadDirectory(file.get())) break;
  }
  // TIFFReadDirectory returns 0 both at the last page and on a damaged directory: tell them apart.
  if (file.had_error()) file.fail("corrupt or truncated TIFF directory");
}

/// Name order with digit runs compared as numbers (slice2 < slice10); ties fall back to plain order.
bool natural_less(const std::string& a, const std::string& b) {
  const auto is_digit = [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; };
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (is_digit(a[i]) && is_digit(b[j])) {
      const std::size_t a_end = std::find_if_not(a.begin() + i, a.end(), is_digit) - a.begin();
      const std::size_t b_end = std::find_if_not(b.begin() + j, b.end(), is_digit) - b.begin();
      while (i + 1 < a_end && a[i] == '0') ++i;  // leading zeros do not change the number
      while (j + 1 < b_end && b[j] == '0') ++j;
      const std::string a_number = a.substr(i, a_end - i), b_number = b.substr(j, b_end - j);
      if (a_number.size() != b_number.size()) return a_number.size() < b_number.size();
      if (a_number != b_number) return a_number < b_number;
      i = a_end;
      j = b_end;
    } else {
      if (a[i] != b[j]) return a[i] < b[j];
      ++i;
      ++j;
    }
  }
  if (a.size() - i != b.size() - j) return a.size() - i < b.size() - j;
  return a < b;
}

}  // namespace

RawVolume read_tiff(const std::string& path) {
  RawVolume volume;
  append_tiff(path, volume);
  return volume;
}

RawVolume read_tiff_folder(const std::string& folder) {
  std::vector<std::string> names;
  std::error_code error;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder, error)) {
    const std::string extension = image_extension(entry.path().string());
    if (entry.is_regular_file() && (extension == ".tif" || extension == ".tiff"))
      names.push_back(entry.path().filename().string());
  }
  if (error) throw InputError(fmt::format("{}: cannot list the folder ({})", folder, error.message()));
  if (names.empty()) throw InputError(fmt::format("{}: the folder has no .tif or .tiff slices", folder));
  std::sort(names.begin(), names.end(), natural_less);
  RawVolume volume;
  for (const std::string& name : names) append_tiff((fs::path(folder) / name).string(), volume);
  return volume;
}

}  // namespace demfem::meshing
