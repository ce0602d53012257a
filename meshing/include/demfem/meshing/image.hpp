#pragma once
// Voxel images (DESIGN.md §2): voxel (i,j,k) occupies [i,i+1)x[j,j+1)x[k,k+1), linear index
// i + nx*(j + ny*k) (x fastest), z is the loading axis. After phase selection every voxel is
// 1 (solid) or 0 (pore).
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace demfem::meshing {

using Dims = std::array<std::int64_t, 3>;

/// A binary voxel image: data[i + nx*(j + ny*k)] is 1 for solid, 0 for pore.
struct VoxelImage {
  Dims dims{0, 0, 0};
  std::vector<std::uint8_t> data;
  double voxel_size_m = 0.0;  // physical edge length of one voxel; 0 = unknown

  std::int64_t nx() const { return dims[0]; }
  std::int64_t ny() const { return dims[1]; }
  std::int64_t nz() const { return dims[2]; }
  std::size_t size() const { return static_cast<std::size_t>(dims[0] * dims[1] * dims[2]); }
  std::size_t index(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return static_cast<std::size_t>(i + dims[0] * (j + dims[1] * k));
  }
  bool solid(std::int64_t i, std::int64_t j, std::int64_t k) const { return data[index(i, j, k)] != 0; }
  std::size_t count_solid() const;
  double porosity() const;
};

/// The extension of path, lower-cased (".tif"): what the readers and writers dispatch on.
std::string image_extension(const std::string& path);

/// "NX x NY x NZ", for messages.
std::string to_string(const Dims& dims);

/// nx*ny*nz; InputError naming source if a dimension is not positive or the product overflows.
std::size_t checked_voxel_count(const Dims& dims, const std::string& source);

/// Makes an all-pore image of the given dimensions (throws InputError for a non-positive dimension).
VoxelImage make_image(const Dims& dims, double voxel_size_m = 0.0);

/// A grey or label image as stored in a file, before the solid phase is chosen.
struct RawVolume {
  Dims dims{0, 0, 0};
  std::vector<std::uint8_t> values;
  double voxel_size_m = 0.0;
};

/// Which stored values are solid. Without solid_values or threshold the data must already be
/// binary (only 0 and 1; 1 = solid), otherwise selection is an InputError naming the values seen.
struct PhaseSelection {
  std::vector<int> solid_values;         // --solid V[,V...]
  std::optional<double> threshold;       // --threshold T: value >= T is solid
};

/// A box of voxels: origin (the first voxel) and size, in voxels of the image it is cut from.
struct Crop {
  Dims origin{0, 0, 0};
  Dims size{0, 0, 0};
};

/// The voxels of `crop` as an image of their own (voxel (0,0,0) is the crop's origin); InputError naming
/// the crop and the image's dimensions when the box does not lie inside the image.
VoxelImage crop_image(const VoxelImage& image, const Crop& crop);

struct ReadOptions {
  std::optional<Dims> dims;              // required for headerless .raw; checked against headers otherwise
  PhaseSelection phase;
  bool allow_no_solid = false;           // an image without solid is an error unless this is set
  std::optional<Crop> crop;              // applied after the phase selection, before the "no solid" check
};

/// Reads a volume by extension: .raw (needs dims), .mhd (+ its raw file), .tif/.tiff (multi-page),
/// a directory of .tif slices (see read_tiff_folder), .npy (uint8/bool, C or Fortran order).
/// Every failure (missing file, size mismatch, truncation, corrupt header, unsupported element type)
/// is an InputError naming the file and the problem.
RawVolume read_volume(const std::string& path, const std::optional<Dims>& dims);

// The format readers behind read_volume. Stored values are returned unchanged (bool as 0/1).
/// Headerless uint8, x fastest; the file must hold exactly nx*ny*nz bytes.
RawVolume read_raw(const std::string& path, const Dims& dims);
/// MetaImage header (NDims 3, DimSize, ElementType MET_UCHAR, ElementDataFile relative to the
/// header, optional HeaderSize). ElementSpacing is read in metres and must be isotropic (demfem
/// works in cubic voxels; an anisotropic spacing is an error); spacing 1, the MetaImage default
/// and what write_mhd writes for an unknown size, means "unknown" (voxel_size_m = 0).
RawVolume read_mhd(const std::string& path);
/// Multi-page TIFF: page k is slice z = k, pixel row j and column i are y = j and x = i. Pages:
/// one sample per pixel, 8-bit or 1-bit unsigned, all the same size, strips or tiles, any libtiff
/// codec. Photometric and Orientation are ignored (the stored values are what counts).
RawVolume read_tiff(const std::string& path);
/// Every .tif/.tiff file of a folder in name order (digit runs compared as numbers, so slice2
/// comes before slice10); each file contributes its pages as consecutive slices.
RawVolume read_tiff_folder(const std::string& folder);
/// NumPy .npy (versions 1-3), dtype uint8 or bool, shape (nz, ny, nx): a[z, y, x] is voxel
/// (x, y, z), as numpy's `np.fromfile(f, np.uint8).reshape(nz, ny, nx)`; C or Fortran order.
RawVolume read_npy(const std::string& path);

/// Applies the phase selection; InputError for non-binary data without a selection.
VoxelImage select_solid(const RawVolume& volume, const PhaseSelection& phase);

/// read_volume + select_solid + crop + the "no solid at all" check (unless allowed).
VoxelImage read_image(const std::string& path, const ReadOptions& options);

/// Writes path (must end in .mhd) and the raw file next to it (same stem, .raw).
void write_mhd(const std::string& path, const VoxelImage& image);
/// Writes headerless uint8 raw (x fastest).
void write_raw(const std::string& path, const VoxelImage& image);
/// Writes a ParaView .vti (voxel units, spacing 1) with the cell data array "solid" and the field
/// voxel_size_m.
void write_vti(const std::string& path, const VoxelImage& image);
/// Writes by extension: .raw, .mhd (+ .raw) or .vti; anything else is an InputError.
void write_image(const std::string& path, const VoxelImage& image);

}  // namespace demfem::meshing
