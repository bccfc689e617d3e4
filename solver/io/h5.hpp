#pragma once
// A thin RAII layer over the HDF5 C API: just what the result file needs.
#include <hdf5.h>

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace slidewave::h5 {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A write that failed because the file system has no room, or the process may
// not write a file that large (ENOSPC, EDQUOT, EFBIG, as HDF5's file driver
// reports them): the disk's fault, not the run's. The run may be resumed from
// its last complete checkpoint once there is room.
class NoSpace : public Error {
 public:
  // `need`: the bytes of room the write asked for, where known (else 0).
  explicit NoSpace(const std::string& what, std::uint64_t need = 0) : Error(what), need_(need) {}
  std::uint64_t need() const { return need_; }

 private:
  std::uint64_t need_;
};

// The bytes an unprivileged writer may still put on the file system of `dir`
// (statvfs f_bavail x f_frsize); the largest number when it cannot be read.
// Test hook: SLIDEWAVE_FAILPOINT=free-bytes:FILE reads the number from FILE
// instead (while FILE exists), so that a test can fill and free a disk.
std::uint64_t freeBytes(const std::string& dir);

// flush (below), then fsync: what was written before is on the disk, also after a
// power cut or a crash of the machine, and comes before what follows (a
// checkpoint's data before its mark of completion). `file` is a file id.
void sync(hid_t file);
// The syncs this process has made (for tests).
std::uint64_t syncCount();
// fsync of a directory, so that a file created in it stays after a power cut.
void syncDirectory(const std::string& dir);

// Throws `what: strerror(err)`, as NoSpace for the errors of a full disk.
[[noreturn]] void throwSystemError(const std::string& what, int err);

// Owns one HDF5 identifier (file, group, dataset, ...).
class Handle {
 public:
  Handle() = default;
  explicit Handle(hid_t id) : id_(id) {}
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(o.id_) { o.id_ = -1; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      o.id_ = -1;
    }
    return *this;
  }
  ~Handle() { reset(); }
  hid_t get() const { return id_; }
  explicit operator bool() const { return id_ >= 0; }
  void reset();
  // Lets the identifier go without closing it.
  void release() { id_ = -1; }

 private:
  hid_t id_ = -1;
};

template <class T>
hid_t nativeType();
template <>
inline hid_t nativeType<double>() {
  return H5T_NATIVE_DOUBLE;
}
template <>
inline hid_t nativeType<std::int32_t>() {
  return H5T_NATIVE_INT32;
}
template <>
inline hid_t nativeType<std::int64_t>() {
  return H5T_NATIVE_INT64;
}
template <>
inline hid_t nativeType<std::uint8_t>() {
  return H5T_NATIVE_UINT8;
}
template <>
inline hid_t nativeType<std::uint64_t>() {
  return H5T_NATIVE_UINT64;
}

Handle createFile(const std::string& path);  // truncates
// Writes everything buffered for `file` to the operating system (a crash of
// the process then loses none of it; a power cut may: sync); throws (NoSpace
// when the disk is full) if any of it could not be written. Every mark that
// says "what came before is on disk" must come after a sync.
void flush(hid_t file);
// Whether another program holds HDF5's lock (flock) on the file at `path`:
// a run writing it, or a reader. False when there is no such file.
bool lockedByAnother(const std::string& path);
// Whether `path` is missing, empty, or starts with the HDF5 signature (files
// this code writes have no user block). Unreadable: true (the create says why).
bool missingEmptyOrHdf5(const std::string& path);
Handle openFile(const std::string& path, bool writable);
Handle openOrCreateGroup(hid_t loc, const std::string& name);
Handle openGroup(hid_t loc, const std::string& name);
bool exists(hid_t loc, const std::string& name);
void remove(hid_t loc, const std::string& name);

// Writes a dataset of shape dims, creating it (chunked, extendible along the
// first axis) or resizing it in place, so that rewriting a checkpoint or a
// series reuses its storage instead of growing the file. With first_row > 0
// and the dataset already there, only rows [first_row, dims[0]) are written:
// the rows before are taken to hold data[0 .. first_row) already (appending
// to a series costs the new rows, not the whole series again).
void writeRaw(hid_t loc, const std::string& name, hid_t type, const void* data,
              const std::vector<hsize_t>& dims, hsize_t first_row = 0);
template <class T>
void write(hid_t loc, const std::string& name, const std::vector<T>& data,
           std::vector<hsize_t> dims = {}, hsize_t first_row = 0) {
  if (dims.empty()) dims = {static_cast<hsize_t>(data.size())};
  writeRaw(loc, name, nativeType<T>(), data.data(), dims, first_row);
}

std::vector<hsize_t> shape(hid_t loc, const std::string& name);
void readRaw(hid_t loc, const std::string& name, hid_t type, void* data);
template <class T>
std::vector<T> read(hid_t loc, const std::string& name) {
  std::size_t n = 1;
  for (hsize_t d : shape(loc, name)) n *= d;
  std::vector<T> out(n);
  if (n > 0) readRaw(loc, name, nativeType<T>(), out.data());
  return out;
}

void setAttr(hid_t obj, const std::string& name, double value);
void setAttr(hid_t obj, const std::string& name, std::int64_t value);
void setAttr(hid_t obj, const std::string& name, const std::string& value);
void setAttr(hid_t obj, const std::string& name, const std::vector<double>& value);
double attrDouble(hid_t obj, const std::string& name);
std::vector<double> attrDoubles(hid_t obj, const std::string& name);
std::int64_t attrInt(hid_t obj, const std::string& name);
std::string attrString(hid_t obj, const std::string& name);
bool hasAttr(hid_t obj, const std::string& name);
void removeAttr(hid_t obj, const std::string& name);  // if it is there

}  // namespace slidewave::h5
