#include "io/h5.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>

namespace slidewave::h5 {
namespace {

// No clean-up of HDF5 at exit: a file whose write failed is let go without a
// close (result_file.cpp, checkRoom), and closing it at exit while the disk
// is still full would fail, and a second close attempt crashes. Every file
// this code opens is closed by its Handle before the process ends. Must run
// before anything initialises the library, hence a static.
[[maybe_unused]] const herr_t kNoExitHandler = H5dont_atexit();

// The operating system's error behind the failed call, if HDF5's file driver
// recorded one: its messages on the error stack read "..., errno = 28, error
// message = 'No space left on device', ...". 0 if none.
int systemErrorOnStack() {
  int found = 0;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_DOWNWARD,
      [](unsigned, const H5E_error2_t* e, void* out) -> herr_t {
        if (e->desc == nullptr) return 0;
        const char* at = std::strstr(e->desc, "errno = ");
        if (at != nullptr && *static_cast<int*>(out) == 0)
          *static_cast<int*>(out) = std::atoi(at + 8);
        return 0;
      },
      &found);
  return found;
}

[[noreturn]] void fail(const std::string& what) {
  const int err = systemErrorOnStack();
  H5Eclear2(H5E_DEFAULT);
  if (err == 0) throw Error("HDF5: " + what);
  throwSystemError("HDF5: " + what, err);
}

}  // namespace

std::uint64_t freeBytes(const std::string& dir) {
  if (const char* v = std::getenv("SLIDEWAVE_FAILPOINT")) {
    const std::string hook(v), prefix = "free-bytes:";
    if (hook.rfind(prefix, 0) == 0) {
      std::ifstream in(hook.substr(prefix.size()));
      double bytes = 0;
      if (in >> bytes) return bytes <= 0 ? 0 : static_cast<std::uint64_t>(bytes);
    }
  }
  struct statvfs fs {};
  if (statvfs(dir.c_str(), &fs) != 0) return UINT64_MAX;
  return static_cast<std::uint64_t>(fs.f_bavail) * fs.f_frsize;
}

void throwSystemError(const std::string& what, int err) {
  std::string msg = what + ": " + std::strerror(err);
  // HDF5 locks the files it opens; EAGAIN / EWOULDBLOCK is that lock held.
  if (err == EAGAIN || err == EWOULDBLOCK)
    msg += " (the file is locked: another program has it open, such as a run writing it)";
  if (err == ENOSPC || err == EDQUOT || err == EFBIG) throw NoSpace(msg);
  throw Error(msg);
}

namespace {

void check(herr_t status, const std::string& what) {
  if (status < 0) fail(what);
}
hid_t checkId(hid_t id, const std::string& what) {
  if (id < 0) fail(what);
  return id;
}

// HDF5 prints an error stack for every failed call by default; failures are
// reported through exceptions here instead. The setting is per thread in a
// thread-safe HDF5, so every thread that opens a file turns it off.
void quietErrors() {
  thread_local bool done = false;
  if (!done) H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  done = true;
}

Handle openAttr(hid_t obj, const std::string& name) {
  return Handle(checkId(H5Aopen(obj, name.c_str(), H5P_DEFAULT), "no attribute " + name));
}

void writeAttr(hid_t obj, const std::string& name, hid_t type, hid_t space, const void* v) {
  if (H5Aexists(obj, name.c_str()) > 0) check(H5Adelete(obj, name.c_str()), "delete " + name);
  Handle a(checkId(H5Acreate2(obj, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT),
                   "create attribute " + name));
  if (H5Sget_simple_extent_type(space) != H5S_NULL)
    check(H5Awrite(a.get(), type, v), "write attribute " + name);
}

}  // namespace

void Handle::reset() {
  if (id_ < 0) return;
  switch (H5Iget_type(id_)) {
    case H5I_FILE:
      H5Fclose(id_);
      break;
    case H5I_GROUP:
      H5Gclose(id_);
      break;
    case H5I_DATASET:
      H5Dclose(id_);
      break;
    case H5I_DATASPACE:
      H5Sclose(id_);
      break;
    case H5I_DATATYPE:
      H5Tclose(id_);
      break;
    case H5I_ATTR:
      H5Aclose(id_);
      break;
    case H5I_GENPROP_LST:
      H5Pclose(id_);
      break;
    default:
      break;
  }
  id_ = -1;
}

bool lockedByAnother(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool held = ::flock(fd, LOCK_EX | LOCK_NB) != 0 && errno == EWOULDBLOCK;
  ::close(fd);  // releases our lock, if taken
  return held;
}

bool missingEmptyOrHdf5(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return true;
  char head[8] = {};
  in.read(head, sizeof head);
  if (in.gcount() == 0) return true;
  static const char kSignature[8] = {'\x89', 'H', 'D', 'F', '\r', '\n', '\x1a', '\n'};
  return in.gcount() == 8 && std::equal(head, head + 8, kSignature);
}

Handle createFile(const std::string& path) {
  quietErrors();
  // H5Fcreate(H5F_ACC_TRUNC) truncates an existing file before it takes
  // HDF5's lock (flock) on it, so a second run with the same --out emptied
  // the result of a run still writing it and then failed on the lock
  // (measured: the first run's file 0 bytes, unreadable at its end). Ask for
  // the lock first, on a descriptor of our own, and leave the file alone when
  // another program holds one (a writer, or a reader such as h5py).
  if (lockedByAnother(path)) throwSystemError("HDF5: create " + path, EWOULDBLOCK);
  // The 1.8 file format at least: its object headers store attributes over
  // 64 KiB (a scenario's JSON with a ground profile of thousands of points;
  // the original format refused it, and slidewave-run with it).
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS));
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST), "file format");
  return Handle(
      checkId(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), "create " + path));
}

void flush(hid_t file) { check(H5Fflush(file, H5F_SCOPE_GLOBAL), "write to disk"); }

namespace {
std::atomic<std::uint64_t> g_syncs{0};
}

void sync(hid_t file) {
  flush(file);
  void* handle = nullptr;
  check(H5Fget_vfd_handle(file, H5P_DEFAULT, &handle), "find the file's descriptor");
  if (handle == nullptr) throw Error("HDF5: the file has no descriptor to sync");
  if (::fsync(*static_cast<int*>(handle)) != 0) throwSystemError("HDF5: sync to disk", errno);
  ++g_syncs;
}

std::uint64_t syncCount() { return g_syncs.load(); }

void syncDirectory(const std::string& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) throwSystemError("open " + dir, errno);
  const int rc = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (rc != 0) throwSystemError("sync " + dir, err);
}

Handle openFile(const std::string& path, bool writable) {
  quietErrors();
  return Handle(
      checkId(H5Fopen(path.c_str(), writable ? H5F_ACC_RDWR : H5F_ACC_RDONLY, H5P_DEFAULT),
              "open " + path));
}

bool exists(hid_t loc, const std::string& name) {
  // Check each path component so that a missing parent is not an error.
  std::size_t pos = 0;
  while (true) {
    pos = name.find('/', pos + 1);
    const std::string part = name.substr(0, pos);
    if (H5Lexists(loc, part.c_str(), H5P_DEFAULT) <= 0) return false;
    if (pos == std::string::npos) return true;
  }
}

Handle openGroup(hid_t loc, const std::string& name) {
  return Handle(checkId(H5Gopen2(loc, name.c_str(), H5P_DEFAULT), "open group " + name));
}

Handle openOrCreateGroup(hid_t loc, const std::string& name) {
  if (exists(loc, name)) return openGroup(loc, name);
  Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
  H5Pset_create_intermediate_group(lcpl.get(), 1);
  return Handle(checkId(H5Gcreate2(loc, name.c_str(), lcpl.get(), H5P_DEFAULT, H5P_DEFAULT),
                        "create group " + name));
}

void remove(hid_t loc, const std::string& name) {
  if (exists(loc, name)) check(H5Ldelete(loc, name.c_str(), H5P_DEFAULT), "delete " + name);
}

void writeRaw(hid_t loc, const std::string& name, hid_t type, const void* data,
              const std::vector<hsize_t>& dims, hsize_t first_row) {
  const int rank = static_cast<int>(dims.size());
  Handle space(H5Screate_simple(rank, dims.data(), nullptr));
  Handle ds;
  bool existed = false;
  if (exists(loc, name)) {
    ds = Handle(checkId(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), "open " + name));
    Handle old(H5Dget_space(ds.get()));
    if (H5Sget_simple_extent_ndims(old.get()) != rank) {
      ds.reset();
      remove(loc, name);
    } else {
      check(H5Dset_extent(ds.get(), dims.data()), "resize " + name);
      existed = true;
    }
  }
  if (!ds) {
    std::vector<hsize_t> maxdims(dims), chunk(dims);
    maxdims[0] = H5S_UNLIMITED;
    hsize_t row = 1;
    for (int k = 1; k < rank; ++k) row *= dims[k];
    // Chunks of up to 64 Ki elements, and at least 1,024 rows where that
    // fits: a series created empty once had chunks of one row, and each
    // rewrite touched every chunk (2,000 samples and 20 checkpoints: 0.3 ms
    // per sample).
    const hsize_t cap = std::max<hsize_t>(1, 65536 / std::max<hsize_t>(row, 1));
    chunk[0] = std::max(std::min<hsize_t>(1024, cap), std::min(dims[0], cap));
    for (int k = 1; k < rank; ++k) chunk[k] = std::max<hsize_t>(dims[k], 1);
    Handle fspace(H5Screate_simple(rank, dims.data(), maxdims.data()));
    Handle dcpl(H5Pcreate(H5P_DATASET_CREATE));
    check(H5Pset_chunk(dcpl.get(), rank, chunk.data()), "chunk " + name);
    Handle lcpl(H5Pcreate(H5P_LINK_CREATE));
    H5Pset_create_intermediate_group(lcpl.get(), 1);
    ds = Handle(checkId(
        H5Dcreate2(loc, name.c_str(), type, fspace.get(), lcpl.get(), dcpl.get(), H5P_DEFAULT),
        "create " + name));
  }
  hsize_t total = 1;
  for (hsize_t d : dims) total *= d;
  if (total == 0) return;
  if (!existed || first_row == 0) {
    check(H5Dwrite(ds.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "write " + name);
    return;
  }
  if (first_row >= dims[0]) return;
  // Rows [first_row, dims[0]) of the file from the same rows of data.
  std::vector<hsize_t> start(dims.size(), 0), count(dims);
  start[0] = first_row;
  count[0] = dims[0] - first_row;
  Handle fspace(H5Dget_space(ds.get()));
  check(H5Sselect_hyperslab(fspace.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                            nullptr),
        "select " + name);
  check(H5Sselect_hyperslab(space.get(), H5S_SELECT_SET, start.data(), nullptr, count.data(),
                            nullptr),
        "select " + name);
  check(H5Dwrite(ds.get(), type, space.get(), fspace.get(), H5P_DEFAULT, data), "write " + name);
}

std::vector<hsize_t> shape(hid_t loc, const std::string& name) {
  Handle ds(checkId(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), "open " + name));
  Handle space(H5Dget_space(ds.get()));
  const int rank = H5Sget_simple_extent_ndims(space.get());
  std::vector<hsize_t> dims(static_cast<std::size_t>(std::max(rank, 0)));
  H5Sget_simple_extent_dims(space.get(), dims.data(), nullptr);
  return dims;
}

void readRaw(hid_t loc, const std::string& name, hid_t type, void* data) {
  Handle ds(checkId(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), "open " + name));
  check(H5Dread(ds.get(), type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "read " + name);
}

void setAttr(hid_t obj, const std::string& name, double value) {
  Handle space(H5Screate(H5S_SCALAR));
  writeAttr(obj, name, H5T_NATIVE_DOUBLE, space.get(), &value);
}

void setAttr(hid_t obj, const std::string& name, std::int64_t value) {
  Handle space(H5Screate(H5S_SCALAR));
  writeAttr(obj, name, H5T_NATIVE_INT64, space.get(), &value);
}

void setAttr(hid_t obj, const std::string& name, const std::vector<double>& value) {
  const hsize_t n = value.size();
  // An empty list is a null dataspace: HDF5 has no zero-length simple one.
  Handle space(n == 0 ? H5Screate(H5S_NULL) : H5Screate_simple(1, &n, nullptr));
  writeAttr(obj, name, H5T_NATIVE_DOUBLE, space.get(), value.data());
}

void setAttr(hid_t obj, const std::string& name, const std::string& value) {
  // Fixed-length ASCII strings: read by h5py as bytes/str and by ParaView.
  Handle type(H5Tcopy(H5T_C_S1));
  H5Tset_size(type.get(), std::max<std::size_t>(value.size(), 1));
  H5Tset_strpad(type.get(), H5T_STR_NULLPAD);
  Handle space(H5Screate(H5S_SCALAR));
  std::string buf = value.empty() ? std::string(1, '\0') : value;
  writeAttr(obj, name, type.get(), space.get(), buf.data());
}

bool hasAttr(hid_t obj, const std::string& name) { return H5Aexists(obj, name.c_str()) > 0; }

void removeAttr(hid_t obj, const std::string& name) {
  if (hasAttr(obj, name)) check(H5Adelete(obj, name.c_str()), "delete attribute " + name);
}

double attrDouble(hid_t obj, const std::string& name) {
  Handle a = openAttr(obj, name);
  double v = 0.0;
  check(H5Aread(a.get(), H5T_NATIVE_DOUBLE, &v), "read attribute " + name);
  return v;
}

std::vector<double> attrDoubles(hid_t obj, const std::string& name) {
  Handle a = openAttr(obj, name);
  Handle space(H5Aget_space(a.get()));
  const hssize_t n = H5Sget_simple_extent_npoints(space.get());
  std::vector<double> v(n > 0 ? static_cast<std::size_t>(n) : 0);
  if (!v.empty()) check(H5Aread(a.get(), H5T_NATIVE_DOUBLE, v.data()), "read attribute " + name);
  return v;
}

std::int64_t attrInt(hid_t obj, const std::string& name) {
  Handle a = openAttr(obj, name);
  std::int64_t v = 0;
  check(H5Aread(a.get(), H5T_NATIVE_INT64, &v), "read attribute " + name);
  return v;
}

std::string attrString(hid_t obj, const std::string& name) {
  Handle a = openAttr(obj, name);
  Handle type(H5Aget_type(a.get()));
  const std::size_t n = H5Tget_size(type.get());
  std::string s(n, '\0');
  check(H5Aread(a.get(), type.get(), s.data()), "read attribute " + name);
  s.resize(std::min(s.size(), s.find('\0')));
  return s;
}

}  // namespace slidewave::h5
