// Voxel image readers and writers (issue 2, "Voxel images"): round trips for every format, the
// axis convention, and one test per kind of bad input. Files are written by the tests themselves
// (TIFF with libtiff, .npy by hand) into a fresh temporary folder.
#include <gtest/gtest.h>
#include <tiffio.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "demfem/common/error.hpp"
#include "demfem/meshing/image.hpp"
#include "support/scratch_dir.hpp"

namespace demfem::meshing {
namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

/// The message of the InputError that body throws; a test failure if it throws none. Every message
/// must be one line.
std::string input_error(const std::function<void()>& body) {
  try {
    body();
  } catch (const InputError& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    return message;
  }
  ADD_FAILURE() << "expected an InputError";
  return "";
}

#define EXPECT_INPUT_ERROR(statement, expected_part)                        \
  do {                                                                      \
    const std::string message_ = input_error([&] { statement; });           \
    EXPECT_NE(message_.find(expected_part), std::string::npos) << message_; \
  } while (false)

void write_file(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out << bytes;
  ASSERT_TRUE(out.good()) << path;
}

void write_file(const fs::path& path, const Bytes& bytes) { write_file(path, std::string(bytes.begin(), bytes.end())); }

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

/// Labels that identify the voxel: value(i, j, k) = i + 5 j + 20 k for a 5 x 4 x 3 volume.
constexpr Dims kLabelDims{5, 4, 3};
std::uint8_t label(std::int64_t i, std::int64_t j, std::int64_t k) {
  return static_cast<std::uint8_t>(i + 5 * j + 20 * k);
}
Bytes labels_x_fastest() {
  Bytes values;
  for (std::int64_t k = 0; k < kLabelDims[2]; ++k)
    for (std::int64_t j = 0; j < kLabelDims[1]; ++j)
      for (std::int64_t i = 0; i < kLabelDims[0]; ++i) values.push_back(label(i, j, k));
  return values;
}

VoxelImage random_binary_image(const Dims& dims, unsigned seed, double voxel_size_m = 0.0) {
  VoxelImage image = make_image(dims, voxel_size_m);
  std::mt19937 random(seed);
  for (auto& v : image.data) v = static_cast<std::uint8_t>(random() % 2);
  return image;
}

/// A .npy file: magic, version, little-endian header length, the dict padded to 64 bytes, data.
std::string npy_file(const std::string& dict, const Bytes& data, int major_version = 1) {
  const std::size_t length_bytes = major_version == 1 ? 2 : 4;
  std::string header = dict;
  while ((6 + 2 + length_bytes + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string file = "\x93NUMPY";
  file += static_cast<char>(major_version);
  file += '\0';
  for (std::size_t n = 0; n < length_bytes; ++n) file += static_cast<char>((header.size() >> (8 * n)) & 0xff);
  return file + header + std::string(data.begin(), data.end());
}

struct TiffLayout {
  std::uint16_t bits_per_sample = 8;
  std::uint16_t samples_per_pixel = 1;
  std::uint16_t compression = COMPRESSION_NONE;
  std::uint32_t tile_size = 0;  // 0 = strips; tiles need 8-bit single-sample pages
};

/// Writes one page per entry of pages (each width*height values, rows = y) with libtiff.
void write_tiff(const fs::path& path, const std::vector<Bytes>& pages, std::uint32_t width, std::uint32_t height,
                const TiffLayout& layout = {}) {
  TIFF* tiff = TIFFOpen(path.c_str(), "w");
  ASSERT_NE(tiff, nullptr);
  for (const Bytes& page : pages) {
    TIFFSetField(tiff, TIFFTAG_IMAGEWIDTH, width);
    TIFFSetField(tiff, TIFFTAG_IMAGELENGTH, height);
    TIFFSetField(tiff, TIFFTAG_BITSPERSAMPLE, layout.bits_per_sample);
    TIFFSetField(tiff, TIFFTAG_SAMPLESPERPIXEL, layout.samples_per_pixel);
    TIFFSetField(tiff, TIFFTAG_PHOTOMETRIC, layout.samples_per_pixel == 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK);
    TIFFSetField(tiff, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(tiff, TIFFTAG_COMPRESSION, layout.compression);
    if (pages.size() > 1) TIFFSetField(tiff, TIFFTAG_SUBFILETYPE, FILETYPE_PAGE);
    if (layout.tile_size > 0) {
      TIFFSetField(tiff, TIFFTAG_TILEWIDTH, layout.tile_size);
      TIFFSetField(tiff, TIFFTAG_TILELENGTH, layout.tile_size);
      Bytes tile(static_cast<std::size_t>(TIFFTileSize(tiff)));
      for (std::uint32_t y0 = 0; y0 < height; y0 += layout.tile_size)
        for (std::uint32_t x0 = 0; x0 < width; x0 += layout.tile_size) {
          std::fill(tile.begin(), tile.end(), 0);
          for (std::uint32_t y = y0; y < std::min(height, y0 + layout.tile_size); ++y)
            for (std::uint32_t x = x0; x < std::min(width, x0 + layout.tile_size); ++x)
              tile[(y - y0) * layout.tile_size + (x - x0)] = page[y * width + x];
          ASSERT_GE(TIFFWriteTile(tiff, tile.data(), x0, y0, 0, 0), 0);
        }
    } else {
      TIFFSetField(tiff, TIFFTAG_ROWSPERSTRIP, 2u);
      Bytes row(static_cast<std::size_t>(TIFFScanlineSize(tiff)));
      for (std::uint32_t y = 0; y < height; ++y) {
        std::fill(row.begin(), row.end(), 0);
        for (std::uint32_t x = 0; x < width; ++x) {
          const std::uint8_t v = page[y * width + x];
          if (layout.bits_per_sample == 1) {
            row[x / 8] |= static_cast<std::uint8_t>((v & 1) << (7 - x % 8));
          } else {
            for (std::uint16_t s = 0; s < layout.samples_per_pixel; ++s)
              row[(x * layout.samples_per_pixel + s) * layout.bits_per_sample / 8] = v;  // low byte (little endian)
          }
        }
        ASSERT_EQ(TIFFWriteScanline(tiff, row.data(), y, 0), 1);
      }
    }
    ASSERT_EQ(TIFFWriteDirectory(tiff), 1);
  }
  TIFFClose(tiff);
}

/// A one-page, one-strip, uncompressed 8-bit TIFF written byte by byte with the directory before
/// the pixels (the layout of ImageJ and tifffile, unlike libtiff's directory-after-data).
std::string directory_first_tiff(std::uint32_t width, std::uint32_t height, const Bytes& pixels) {
  std::string file("II*\0", 4);
  const auto put = [&file](std::uint32_t value, int bytes) {
    for (int n = 0; n < bytes; ++n) file += static_cast<char>((value >> (8 * n)) & 0xff);
  };
  put(8, 4);  // first directory right after the header
  const std::vector<std::pair<std::uint16_t, std::uint32_t>> entries{
      {TIFFTAG_IMAGEWIDTH, width},    {TIFFTAG_IMAGELENGTH, height},
      {TIFFTAG_BITSPERSAMPLE, 8},     {TIFFTAG_COMPRESSION, 1},
      {TIFFTAG_PHOTOMETRIC, 1},       {TIFFTAG_STRIPOFFSETS, 0},
      {TIFFTAG_ROWSPERSTRIP, height}, {TIFFTAG_STRIPBYTECOUNTS, width * height}};
  const std::uint32_t data_offset = 8 + 2 + 12 * static_cast<std::uint32_t>(entries.size()) + 4;
  put(static_cast<std::uint32_t>(entries.size()), 2);
  for (const auto& [tag, value] : entries) {
    put(tag, 2);
    put(tag == TIFFTAG_IMAGEWIDTH || tag == TIFFTAG_IMAGELENGTH || tag >= TIFFTAG_STRIPOFFSETS ? 4 : 3,
        2);  // LONG/SHORT
    put(1, 4);
    put(tag == TIFFTAG_STRIPOFFSETS ? data_offset : value, 4);
  }
  put(0, 4);  // no next directory
  return file + std::string(pixels.begin(), pixels.end());
}

/// The z-slices of a label volume as TIFF pages.
std::vector<Bytes> slices_of(const Bytes& values, const Dims& dims) {
  std::vector<Bytes> pages;
  const std::size_t slice = static_cast<std::size_t>(dims[0] * dims[1]);
  for (std::int64_t k = 0; k < dims[2]; ++k)
    pages.emplace_back(values.begin() + static_cast<std::ptrdiff_t>(k * slice),
                       values.begin() + static_cast<std::ptrdiff_t>((k + 1) * slice));
  return pages;
}

class ImageIo : public ::testing::Test {
 protected:
  void SetUp() override {
    folder_ = demfem::testing::scratch_dir();
  }
  void TearDown() override { fs::remove_all(folder_); }
  std::string file(const std::string& name) const { return (folder_ / name).string(); }

  fs::path folder_;
};

// ---- VoxelImage basics and writers ------------------------------------------------------------

TEST_F(ImageIo, MakeImageIsAllPoreAndRejectsBadDims) {
  const VoxelImage image = make_image({3, 2, 4}, 1e-6);
  EXPECT_EQ(image.size(), 24u);
  EXPECT_EQ(image.count_solid(), 0u);
  EXPECT_DOUBLE_EQ(image.porosity(), 1.0);
  EXPECT_INPUT_ERROR(make_image({3, 0, 4}), "must all be positive");
  EXPECT_INPUT_ERROR(make_image({-1, 2, 4}), "must all be positive");
}

TEST_F(ImageIo, RawRoundTrip) {
  const VoxelImage image = random_binary_image({7, 5, 3}, 1);
  write_raw(file("a.raw"), image);
  EXPECT_EQ(fs::file_size(file("a.raw")), 105u);
  const VoxelImage back = read_image(file("a.raw"), {Dims{7, 5, 3}, {}, false, {}});
  EXPECT_EQ(back.dims, image.dims);
  EXPECT_EQ(back.data, image.data);
  EXPECT_EQ(back.voxel_size_m, 0.0);
  EXPECT_DOUBLE_EQ(back.porosity(), image.porosity());
}

TEST_F(ImageIo, CropKeepsTheVoxelsOfItsBox) {
  const VoxelImage image = random_binary_image({7, 5, 4}, 3);
  write_raw(file("a.raw"), image);
  ReadOptions options{Dims{7, 5, 4}, {}, true, Crop{{2, 1, 1}, {4, 3, 2}}};
  const VoxelImage crop = read_image(file("a.raw"), options);
  ASSERT_EQ(crop.dims, (Dims{4, 3, 2}));
  for (std::int64_t k = 0; k < 2; ++k)
    for (std::int64_t j = 0; j < 3; ++j)
      for (std::int64_t i = 0; i < 4; ++i) EXPECT_EQ(crop.solid(i, j, k), image.solid(i + 2, j + 1, k + 1));
  EXPECT_EQ(crop_image(image, {{0, 0, 0}, image.dims}).data, image.data);
  EXPECT_INPUT_ERROR(crop_image(image, {{4, 0, 0}, {4, 1, 1}}), "does not lie inside the image of 7 x 5 x 4 voxels");
  EXPECT_INPUT_ERROR(crop_image(image, {{0, 0, -1}, {1, 1, 1}}), "crop origin 0 x 0 x -1");
  EXPECT_INPUT_ERROR(crop_image(image, {{0, 0, 0}, {1, 0, 1}}), "does not lie inside");
  // The message names the file; a crop without solid is an image without solid.
  options.crop = Crop{{6, 4, 3}, {2, 1, 1}};
  EXPECT_INPUT_ERROR(read_image(file("a.raw"), options), file("a.raw") + ": crop origin");
}

TEST_F(ImageIo, RawNeedsDimsOfTheRightSize) {
  write_file(file("a.raw"), Bytes(60, 1));
  EXPECT_INPUT_ERROR(read_image(file("a.raw"), {}), "needs --dims");
  EXPECT_INPUT_ERROR(read_image(file("a.raw"), {Dims{4, 4, 4}, {}, false, {}}),
                     file("a.raw") + " has 60 bytes, expected nx*ny*nz = 64 for dims 4 x 4 x 4");
  EXPECT_INPUT_ERROR(read_image(file("a.raw"), {Dims{3, 4, 4}, {}, false, {}}), "has 60 bytes, expected nx*ny*nz = 48");
  EXPECT_INPUT_ERROR(read_image(file("a.raw"), {Dims{6, 5, 0}, {}, false, {}}), "must all be positive");
}

TEST_F(ImageIo, MissingFileAndUnknownFormat) {
  EXPECT_INPUT_ERROR(read_image(file("nothing.raw"), {Dims{2, 2, 2}, {}, false, {}}), file("nothing.raw") + ": no such");
  EXPECT_INPUT_ERROR(read_volume(file("nothing.tif"), {}), "no such");
  EXPECT_INPUT_ERROR(read_tiff(file("nothing.tif")), "cannot open");
  write_file(file("image.png"), Bytes(8, 0));
  EXPECT_INPUT_ERROR(read_volume(file("image.png"), {}), "unknown image format '.png'");
}

TEST_F(ImageIo, MhdRoundTripKeepsVoxelSize) {
  const VoxelImage image = random_binary_image({6, 5, 4}, 2, 5.345e-06);
  write_mhd(file("a.mhd"), image);
  EXPECT_TRUE(fs::exists(file("a.raw")));
  EXPECT_NE(read_file(file("a.mhd")).find("ElementDataFile = a.raw"), std::string::npos);
  const VoxelImage back = read_image(file("a.mhd"), {});
  EXPECT_EQ(back.dims, image.dims);
  EXPECT_EQ(back.data, image.data);
  EXPECT_EQ(back.voxel_size_m, 5.345e-06);
}

TEST_F(ImageIo, MhdUnknownVoxelSizeIsSpacingOne) {
  write_mhd(file("b.mhd"), random_binary_image({3, 3, 3}, 3));
  EXPECT_NE(read_file(file("b.mhd")).find("ElementSpacing = 1 1 1"), std::string::npos);
  EXPECT_EQ(read_volume(file("b.mhd"), {}).voxel_size_m, 0.0);
}

TEST_F(ImageIo, MhdHandWrittenWithHeaderSizeAndDataInASubfolder) {
  fs::create_directories(folder_ / "data");
  const Bytes values = labels_x_fastest();
  Bytes with_header(16 + values.size(), 0xEE);
  std::copy(values.begin(), values.end(), with_header.begin() + 16);
  write_file(folder_ / "data" / "labels.bin", with_header);
  write_file(file("labels.mhd"),
             "ObjectType = Image\r\nNDims = 3\r\n\r\nOffset = 0 0 0\r\nTransformMatrix = 1 0 0 0 1 0 0 0 1\r\n"
             "DimSize = 5 4 3\r\nElementSpacing = 2e-6 2e-6 2e-6\r\nBinaryDataByteOrderMSB = True\r\n"
             "HeaderSize = 16\r\nElementType = MET_UCHAR\r\nElementDataFile = data/labels.bin\r\n");
  const RawVolume volume = read_volume(file("labels.mhd"), Dims{5, 4, 3});
  EXPECT_EQ(volume.dims, kLabelDims);
  EXPECT_EQ(volume.values, values);
  EXPECT_EQ(volume.voxel_size_m, 2e-6);

  write_file(
      file("tail.mhd"),
      "NDims = 3\nDimSize = 5 4 3\nHeaderSize = -1\nElementType = MET_UCHAR\nElementDataFile = data/labels.bin\n");
  EXPECT_EQ(read_volume(file("tail.mhd"), {}).values, values);
}

TEST_F(ImageIo, MhdBadHeaders) {
  write_file(file("d.raw"), Bytes(8, 1));
  const auto header_with = [&](const std::string& name, const std::string& fields) {
    write_file(file(name), "NDims = 3\nDimSize = 2 2 2\n" + fields);
    return file(name);
  };
  EXPECT_INPUT_ERROR(read_volume(header_with("short.mhd", "ElementType = MET_SHORT\nElementDataFile = d.raw\n"), {}),
                     "unsupported element type MET_SHORT");
  EXPECT_INPUT_ERROR(read_volume(header_with("char.mhd", "ElementType = MET_CHAR\nElementDataFile = d.raw\n"), {}),
                     "unsupported element type MET_CHAR");
  EXPECT_INPUT_ERROR(
      read_volume(
          header_with("aniso.mhd", "ElementSpacing = 1 1 2\nElementType = MET_UCHAR\nElementDataFile = d.raw\n"), {}),
      "anisotropic ElementSpacing");
  EXPECT_INPUT_ERROR(read_volume(header_with("local.mhd", "ElementType = MET_UCHAR\nElementDataFile = LOCAL\n"), {}),
                     "LOCAL");
  EXPECT_INPUT_ERROR(
      read_volume(header_with("zip.mhd", "CompressedData = True\nElementType = MET_UCHAR\nElementDataFile = d.raw\n"),
                  {}),
      "CompressedData");
  EXPECT_INPUT_ERROR(
      read_volume(header_with("nodata.mhd", "ElementType = MET_UCHAR\nElementDataFile = gone.raw\n"), {}),
      "gone.raw: no such file");
  EXPECT_INPUT_ERROR(read_volume(header_with("nofile.mhd", "ElementType = MET_UCHAR\n"), {}), "no ElementDataFile");
  EXPECT_INPUT_ERROR(
      read_volume(header_with("size.mhd", "ElementType = MET_UCHAR\nElementDataFile = d.raw\n"), Dims{2, 2, 3}),
      "the file has dims 2 x 2 x 2 but --dims says 2 x 2 x 3");
  write_file(file("d2.mhd"), "NDims = 2\nDimSize = 2 4\nElementType = MET_UCHAR\nElementDataFile = d.raw\n");
  EXPECT_INPUT_ERROR(read_volume(file("d2.mhd"), {}), "only 3-D");
  write_file(file("dims.mhd"), "NDims = 3\nDimSize = 2 x 2\nElementType = MET_UCHAR\nElementDataFile = d.raw\n");
  EXPECT_INPUT_ERROR(read_volume(file("dims.mhd"), {}), "DimSize = '2 x 2' is not a list of 3 numbers");
  write_file(file("big.mhd"), "NDims = 3\nDimSize = 2 2 3\nElementType = MET_UCHAR\nElementDataFile = d.raw\n");
  EXPECT_INPUT_ERROR(read_volume(file("big.mhd"), {}), "d.raw has 8 bytes, expected nx*ny*nz = 12 for dims 2 x 2 x 3");
  write_file(file("binary.mhd"), Bytes{0x93, 0x00, 0x17, 0xff});
  EXPECT_INPUT_ERROR(read_volume(file("binary.mhd"), {}), "not a MetaImage header");
}

TEST_F(ImageIo, VtiHoldsTheSolidCellsInOrder) {
  const VoxelImage image = random_binary_image({4, 3, 2}, 4, 3e-6);
  write_vti(file("a.vti"), image);
  const std::string text = read_file(file("a.vti"));
  EXPECT_NE(text.find(R"(type="ImageData")"), std::string::npos);
  EXPECT_NE(text.find(R"(WholeExtent="0 4 0 3 0 2")"), std::string::npos);
  EXPECT_NE(text.find(R"(Name="solid")"), std::string::npos);
  const std::size_t start = text.find("<AppendedData encoding=\"raw\">\n_");
  ASSERT_NE(start, std::string::npos);
  const std::size_t data = start + std::string("<AppendedData encoding=\"raw\">\n_").size();
  std::uint64_t byte_count = 0;
  std::memcpy(&byte_count, text.data() + data, sizeof byte_count);
  ASSERT_EQ(byte_count, image.size());
  EXPECT_EQ(Bytes(text.begin() + static_cast<std::ptrdiff_t>(data + 8),
                  text.begin() + static_cast<std::ptrdiff_t>(data + 8 + byte_count)),
            image.data);
  EXPECT_NE(text.find("</AppendedData>\n</VTKFile>"), std::string::npos);
}

TEST_F(ImageIo, WriteImageDispatchesOnTheExtension) {
  const VoxelImage image = random_binary_image({3, 2, 2}, 5);
  write_image(file("x.vti"), image);
  write_image(file("x.mhd"), image);
  EXPECT_TRUE(fs::exists(file("x.raw")));
  EXPECT_INPUT_ERROR(write_image(file("x.png"), image), "unknown output format '.png'");
  EXPECT_INPUT_ERROR(write_mhd(file("x.hdr"), image), "must end in .mhd");
  EXPECT_INPUT_ERROR(write_raw((folder_ / "no" / "such" / "x.raw").string(), image), "cannot write");
}

// ---- TIFF ---------------------------------------------------------------------------------------

TEST_F(ImageIo, TiffMultiPageRoundTripRowsAreY) {
  const Bytes values = labels_x_fastest();
  write_tiff(file("labels.tif"), slices_of(values, kLabelDims), 5, 4, {8, 1, COMPRESSION_LZW, 0});
  const RawVolume volume = read_volume(file("labels.tif"), {});
  EXPECT_EQ(volume.dims, kLabelDims);
  EXPECT_EQ(volume.values, values);
}

TEST_F(ImageIo, TiffBilevelWithPaddedRows) {
  const VoxelImage image = random_binary_image({13, 6, 3}, 6);
  write_tiff(file("bits.tiff"), slices_of(image.data, image.dims), 13, 6, {1, 1, COMPRESSION_PACKBITS, 0});
  const VoxelImage back = read_image(file("bits.tiff"), {});
  EXPECT_EQ(back.dims, image.dims);
  EXPECT_EQ(back.data, image.data);
}

TEST_F(ImageIo, TiffTiledPages) {
  const Dims dims{20, 18, 2};
  Bytes values(static_cast<std::size_t>(20 * 18 * 2));
  for (std::size_t n = 0; n < values.size(); ++n) values[n] = static_cast<std::uint8_t>(n * 7);
  write_tiff(file("tiles.tif"), slices_of(values, dims), 20, 18, {8, 1, COMPRESSION_ADOBE_DEFLATE, 16});
  const RawVolume volume = read_volume(file("tiles.tif"), {});
  EXPECT_EQ(volume.dims, dims);
  EXPECT_EQ(volume.values, values);
}

TEST_F(ImageIo, TiffFolderOfSlicesInNaturalNameOrder) {
  const Dims dims{4, 3, 11};
  const VoxelImage image = random_binary_image(dims, 7);
  const std::vector<Bytes> pages = slices_of(image.data, dims);
  fs::create_directories(folder_ / "slices");
  for (std::size_t k = 0; k < pages.size(); ++k)  // slice_0 .. slice_10: plain name order would be wrong
    write_tiff(folder_ / "slices" / ("slice_" + std::to_string(k) + (k % 2 ? ".TIF" : ".tiff")), {pages[k]}, 4, 3);
  write_file(folder_ / "slices" / "notes.txt", "not a slice");
  const VoxelImage back = read_image((folder_ / "slices").string(), {Dims{4, 3, 11}, {}, false, {}});
  EXPECT_EQ(back.dims, dims);
  EXPECT_EQ(back.data, image.data);
}

TEST_F(ImageIo, TiffFolderErrors) {
  fs::create_directories(folder_ / "empty");
  write_file(folder_ / "empty" / "readme.md", "no slices");
  EXPECT_INPUT_ERROR(read_volume((folder_ / "empty").string(), {}), "has no .tif or .tiff slices");
  fs::create_directories(folder_ / "mixed");
  write_tiff(folder_ / "mixed" / "z0.tif", {Bytes(12, 1)}, 4, 3);
  write_tiff(folder_ / "mixed" / "z1.tif", {Bytes(12, 1)}, 3, 4);
  EXPECT_INPUT_ERROR(read_volume((folder_ / "mixed").string(), {}),
                     "z1.tif: page 1 is 3 x 4 pixels but the first slice is 4 x 3");
}

TEST_F(ImageIo, TiffUnsupportedSampleLayouts) {
  write_tiff(file("rgb.tif"), {Bytes(12, 1)}, 4, 3, {8, 3, COMPRESSION_NONE, 0});
  EXPECT_INPUT_ERROR(read_volume(file("rgb.tif"), {}), "rgb.tif: page 1 has 3 samples per pixel");
  write_tiff(file("deep.tif"), {Bytes(12, 1)}, 4, 3, {16, 1, COMPRESSION_NONE, 0});
  EXPECT_INPUT_ERROR(read_volume(file("deep.tif"), {}), "page 1 has 16 bits per sample");
}

TEST_F(ImageIo, TruncatedTiffIsAnErrorWhereverItIsCut) {
  const Dims dims{64, 48, 4};
  const VoxelImage image = random_binary_image(dims, 8);
  write_tiff(file("full.tif"), slices_of(image.data, dims), 64, 48);
  const std::string full = read_file(file("full.tif"));
  ::testing::internal::CaptureStderr();
  for (const double fraction : {0.1, 0.3, 0.5, 0.7, 0.9, 0.99}) {
    const std::string name = "cut" + std::to_string(static_cast<int>(fraction * 100)) + ".tif";
    write_file(file(name), full.substr(0, static_cast<std::size_t>(fraction * static_cast<double>(full.size()))));
    EXPECT_INPUT_ERROR(read_volume(file(name), {}), file(name) + ": ");
  }
  // Directory first, pixels after it: the cut falls inside the strip.
  const Bytes slice(image.data.begin(), image.data.begin() + 64 * 48);
  write_file(file("first.tif"), directory_first_tiff(64, 48, slice));
  EXPECT_EQ(read_volume(file("first.tif"), {}).values, slice);
  write_file(file("first_cut.tif"), read_file(file("first.tif")).substr(0, 2000));
  EXPECT_INPUT_ERROR(read_volume(file("first_cut.tif"), {}),
                     file("first_cut.tif") + ": page 1 is corrupt or truncated");
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "") << "libtiff must not print";
  EXPECT_EQ(read_volume(file("full.tif"), {}).values, image.data);
}

TEST_F(ImageIo, CorruptTiff) {
  ::testing::internal::CaptureStderr();
  write_file(file("noise.tif"), std::string("this is not a TIFF file at all"));
  EXPECT_INPUT_ERROR(read_volume(file("noise.tif"), {}), "noise.tif: cannot open as TIFF");
  write_file(file("bad_ifd.tif"), std::string("II*\0\xff\xff\xff\x7f", 8) + std::string(100, '\x01'));
  EXPECT_INPUT_ERROR(read_volume(file("bad_ifd.tif"), {}), "bad_ifd.tif: cannot open as TIFF");
  // A valid file whose strip data is overwritten by garbage that the LZW decoder rejects.
  const Dims dims{32, 32, 1};
  const VoxelImage image = random_binary_image(dims, 9);
  write_tiff(file("lzw.tif"), slices_of(image.data, dims), 32, 32, {8, 1, COMPRESSION_LZW, 0});
  std::string bytes = read_file(file("lzw.tif"));
  for (std::size_t n = 8; n < 200; ++n) bytes[n] = '\xff';
  write_file(file("garbled.tif"), bytes);
  EXPECT_INPUT_ERROR(read_volume(file("garbled.tif"), {}), "garbled.tif: page 1 is corrupt or truncated");
  EXPECT_EQ(::testing::internal::GetCapturedStderr(), "") << "libtiff must not print";
}

// ---- NumPy --------------------------------------------------------------------------------------

TEST_F(ImageIo, NpyCOrderAxesAreZYX) {
  write_file(file("c.npy"),
             npy_file("{'descr': '|u1', 'fortran_order': False, 'shape': (3, 4, 5), }", labels_x_fastest()));
  const RawVolume volume = read_volume(file("c.npy"), {});
  EXPECT_EQ(volume.dims, kLabelDims);  // shape (nz, ny, nx) = (3, 4, 5)
  EXPECT_EQ(volume.values, labels_x_fastest());
}

TEST_F(ImageIo, NpyFortranOrderVersion2) {
  Bytes z_fastest;  // array a[z, y, x] in Fortran order: the first index (z) varies fastest
  for (std::int64_t i = 0; i < kLabelDims[0]; ++i)
    for (std::int64_t j = 0; j < kLabelDims[1]; ++j)
      for (std::int64_t k = 0; k < kLabelDims[2]; ++k) z_fastest.push_back(label(i, j, k));
  write_file(file("f.npy"),
             npy_file("{\"descr\": \"<u1\", \"fortran_order\": True, \"shape\": (3,4,5)}", z_fastest, 2));
  const RawVolume volume = read_volume(file("f.npy"), {});
  EXPECT_EQ(volume.dims, kLabelDims);
  EXPECT_EQ(volume.values, labels_x_fastest());
}

TEST_F(ImageIo, NpyBoolVersion3) {
  const VoxelImage image = random_binary_image({5, 4, 3}, 10);
  write_file(file("b.npy"), npy_file("{'descr': '|b1', 'fortran_order': False, 'shape': (3, 4, 5), }", image.data, 3));
  const VoxelImage back = read_image(file("b.npy"), {});
  EXPECT_EQ(back.dims, image.dims);
  EXPECT_EQ(back.data, image.data);
}

TEST_F(ImageIo, NpyTruncatedOrBad) {
  const std::string good_dict = "{'descr': '|u1', 'fortran_order': False, 'shape': (3, 4, 5), }";
  const std::string good = npy_file(good_dict, labels_x_fastest());
  write_file(file("cut.npy"), good.substr(0, good.size() - 7));
  EXPECT_INPUT_ERROR(read_volume(file("cut.npy"), {}),
                     "cut.npy has 181 bytes, expected the .npy header 128 + nx*ny*nz 60 = 188");
  write_file(file("cut_header.npy"), good.substr(0, 40));
  EXPECT_INPUT_ERROR(read_volume(file("cut_header.npy"), {}), "truncated .npy header");
  write_file(file("tiny.npy"), good.substr(0, 5));
  EXPECT_INPUT_ERROR(read_volume(file("tiny.npy"), {}), "not a .npy file");
  write_file(file("magic.npy"), "\x93NUMPX" + good.substr(6));
  EXPECT_INPUT_ERROR(read_volume(file("magic.npy"), {}), "bad magic");
  write_file(file("version.npy"), npy_file(good_dict, labels_x_fastest(), 4));
  EXPECT_INPUT_ERROR(read_volume(file("version.npy"), {}), "unsupported .npy format version 4.0");
  const auto with_dict = [&](const std::string& name, const std::string& dict) {
    write_file(file(name), npy_file(dict, labels_x_fastest()));
    return file(name);
  };
  EXPECT_INPUT_ERROR(read_volume(with_dict("garbage.npy", "not a dict"), {}), "bad .npy header");
  EXPECT_INPUT_ERROR(read_volume(with_dict("noshape.npy", "{'descr': '|u1', 'fortran_order': False}"), {}),
                     "bad .npy header");
  EXPECT_INPUT_ERROR(
      read_volume(with_dict("order.npy", "{'descr': '|u1', 'fortran_order': Maybe, 'shape': (3, 4, 5)}"), {}),
      "expected True or False");
  EXPECT_INPUT_ERROR(
      read_volume(with_dict("shape.npy", "{'descr': '|u1', 'fortran_order': False, 'shape': (3, x)}"), {}),
      "expected a dimension");
  EXPECT_INPUT_ERROR(
      read_volume(with_dict("i2.npy", "{'descr': '<i2', 'fortran_order': False, 'shape': (3, 2, 5)}"), {}),
      "unsupported element type '<i2'");
  EXPECT_INPUT_ERROR(read_volume(with_dict("f4.npy", "{'descr': '<f4', 'fortran_order': False, 'shape': (15,)}"), {}),
                     "unsupported element type '<f4'");
  EXPECT_INPUT_ERROR(read_volume(with_dict("2d.npy", "{'descr': '|u1', 'fortran_order': False, 'shape': (12, 5)}"), {}),
                     "array has 2 dimensions, expected 3");
  EXPECT_INPUT_ERROR(
      read_volume(with_dict("zero.npy", "{'descr': '|u1', 'fortran_order': False, 'shape': (0, 4, 5)}"), {}),
      "must all be positive");
}

// ---- phase selection ----------------------------------------------------------------------------

TEST_F(ImageIo, NonBinaryDataNeedsAPhaseSelection) {
  write_file(file("grey.raw"), Bytes{0, 1, 255, 1, 0, 0, 1, 1});
  const std::string message = input_error([&] { read_image(file("grey.raw"), {Dims{2, 2, 2}, {}, false, {}}); });
  EXPECT_EQ(message, file("grey.raw") +
                         ": image is not binary (values seen: 0, 1, 255); choose the solid phase with --solid or "
                         "--threshold");
  RawVolume many;
  many.dims = {20, 1, 1};
  for (int v = 0; v < 20; ++v) many.values.push_back(static_cast<std::uint8_t>(v));
  EXPECT_INPUT_ERROR(select_solid(many, {}), "values seen: 0, 1, 2, 3, 4, 5, 6, 7 ... (20 distinct values)");
}

TEST_F(ImageIo, SolidValuesAndThreshold) {
  RawVolume labels;
  labels.dims = {6, 1, 1};
  labels.values = {0, 1, 2, 3, 4, 5};
  labels.voxel_size_m = 4e-6;
  const VoxelImage by_value = select_solid(labels, {{1, 3}, std::nullopt});
  EXPECT_EQ(by_value.data, (Bytes{0, 1, 0, 1, 0, 0}));
  EXPECT_EQ(by_value.voxel_size_m, 4e-6);
  EXPECT_EQ(select_solid(labels, {{}, 2.5}).data, (Bytes{0, 0, 0, 1, 1, 1}));
  EXPECT_EQ(select_solid(labels, {{}, 3.0}).data, (Bytes{0, 0, 0, 1, 1, 1}));  // value >= T is solid
  EXPECT_EQ(select_solid(labels, {{}, 0.0}).count_solid(), 6u);
  EXPECT_INPUT_ERROR(select_solid(labels, {{1}, 2.0}), "either --solid or --threshold");
  EXPECT_INPUT_ERROR(select_solid(labels, {{300}, std::nullopt}), "--solid value 300 is outside");
  RawVolume binary = labels;
  binary.values = {1, 0, 1, 1, 0, 0};
  EXPECT_EQ(select_solid(binary, {}).data, binary.values);
  EXPECT_EQ(select_solid(binary, {{0}, std::nullopt}).data, (Bytes{0, 1, 0, 0, 1, 1}));  // the pore phase as solid
}

TEST_F(ImageIo, NoSolidIsAnErrorUnlessAllowedAndFullySolidIsValid) {
  write_file(file("empty.raw"), Bytes(8, 0));
  EXPECT_INPUT_ERROR(read_image(file("empty.raw"), {Dims{2, 2, 2}, {}, false, {}}),
                     file("empty.raw") + ": image has no solid voxels");
  EXPECT_EQ(read_image(file("empty.raw"), {Dims{2, 2, 2}, {}, true, {}}).count_solid(), 0u);
  write_file(file("labels.raw"), Bytes{0, 2, 2, 0, 0, 2, 0, 0});
  EXPECT_INPUT_ERROR(read_image(file("labels.raw"), {Dims{2, 2, 2}, {{7}, std::nullopt}, false, {}}), "no solid voxels");
  write_file(file("full.raw"), Bytes(8, 1));
  const VoxelImage full = read_image(file("full.raw"), {Dims{2, 2, 2}, {}, false, {}});
  EXPECT_EQ(full.count_solid(), 8u);
  EXPECT_DOUBLE_EQ(full.porosity(), 0.0);
}

// ---- real data ----------------------------------------------------------------------------------

TEST(ImageIoRocks, BereaPorosityMatchesItsSidecar) {
  const std::string path = std::string(DEMFEM_ROCKS_DIR) + "/berea_icl_200.raw";
  if (!fs::exists(path)) GTEST_SKIP() << path << " is absent";
  const VoxelImage image = read_image(path, {Dims{200, 200, 200}, {}, false, {}});
  EXPECT_EQ(image.size(), 8000000u);
  EXPECT_NEAR(image.porosity(), 0.19872, 5e-6);  // "computed.porosity" of berea_icl_200.json
}

}  // namespace
}  // namespace demfem::meshing
