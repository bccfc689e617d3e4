#pragma once
// The one HDF5 file of a run: snapshots, probe time series, the latest
// checkpoint and the summary (layout in docs/output-format.md), plus an XDMF
// file beside it through which ParaView reads the snapshots as a time series
// of Polyvertex grids. Writers never compute physics: this is an Observer.
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/observer.hpp"
#include "io/h5.hpp"
#include "time/simulation.hpp"

namespace slidewave {

class ResultFile : public Observer {
 public:
  // Creates (truncates) `path` for a fresh run of `sim`. `metadata` entries
  // become string attributes of the root group (e.g. the scenario JSON).
  ResultFile(const std::string& path, const Simulation& sim,
             const std::map<std::string, std::string>& metadata);

  // Reopens an existing result to continue from its checkpoint: series and
  // snapshots later than the checkpoint are dropped, and so is the summary
  // of the run that wrote it (a file being written has none; finish() writes
  // the new one). `metadata` entries replace root attributes (the longer
  // case of an extension). Use readCheckpoint first.
  struct Resume {};
  ResultFile(const std::string& path, const Simulation& sim, Resume,
             const std::map<std::string, std::string>& metadata = {});

  // Whether `path` holds a complete checkpoint; readCheckpoint reads the
  // newest complete one (of two slots written in turn, see result_file.cpp).
  static bool hasCheckpoint(const std::string& path);
  static Checkpoint readCheckpoint(const std::string& path);
  // A string attribute of the file's root (e.g. scenario_json); empty when
  // the file or the attribute is missing.
  static std::string readRootAttribute(const std::string& path, const std::string& name);

  // The water's highest surface per column over the run (/envelope): the
  // column centres, the highest elevation (NaN: dry all run) and when it was
  // first reached. Empty (no columns) for a file or a run without one.
  struct Envelope {
    std::vector<double> x, elevation, time;
    double dx = 0.0, since = 0.0;
    std::string material;
  };
  // The file's, as last flushed (at a checkpoint or the end); empty where the
  // file has none (written before 2026-12-24, sixth session).
  static Envelope readEnvelope(const std::string& path);
  // This writer's, up to its latest sample.
  Envelope envelope() const;

  void onSample(const ProbeSample& s) override;
  void onSnapshot(const Snapshot& s) override;
  void onCheckpoint(const Checkpoint& ck) override;
  // Writes the series and the summary and flushes; call once at the end.
  void finish(const RunSummary& sum);

  const std::string& path() const { return path_; }
  std::string xdmfPath() const;

 private:
  // Every write goes through here: `bytes` is what it may add to the file,
  // checked against the room left first (result_file.cpp, checkRoom).
  template <class F>
  void writing(std::uint64_t bytes, F&& write);
  std::uint64_t seriesBytes() const;  // what flushSeries may add
  void create(const Simulation& sim, const std::map<std::string, std::string>& metadata);
  void resume(const Simulation& sim);
  void writeSnapshot(const Snapshot& s);
  void writeCheckpoint(const Checkpoint& ck);
  void writeEnd(const RunSummary& sum);
  void writeParameters(const Simulation& sim);
  void setupColumns(const Simulation& sim);  // the deposit's and the envelope's
  void flushSeries();
  void writeXdmf() const;

  std::string path_;
  h5::Handle file_;
  std::size_t gauges_ = 0, materials_ = 0, banks_ = 0, crests_ = 0, bodies_ = 0;
  int dim_ = kDim;
  // Series kept in memory, written at checkpoints and at the end: the rows
  // after series_rows_ (those this object has not written yet).
  std::vector<double> t_, dt_, front_, gauge_, ke_, pe_, ie_, reset_, wall_work_, removed_e_,
      removed_pe_, runup_, over_, body_, body_ke_, body_work_;
  std::vector<std::int64_t> step_, removed_;
  hsize_t series_rows_ = 0;
  struct SnapInfo {
    int index;
    double time;
    std::size_t count;
  };
  std::vector<SnapInfo> snaps_;
  // The checkpoint slot holding the newest complete checkpoint (-1: none
  // yet); the next one goes to the other slot.
  int ck_slot_ = -1;
  int checkpoints_written_ = 0;
  // Deposit profile of the latest snapshot: per column of width dx, the top
  // (centre + dx/2) of each material's particles that have at least
  // kDepositNeighbours fluid particles of their material within 2h (not the
  // strays); written by finish().
  double dx_ = 0.0, x0_ = 0.0, support_ = 0.0;
  std::vector<std::string> material_names_;
  std::vector<std::vector<double>> deposit_;  // [material][column]
  // The surface envelope: per column of Simulation::surfaceColumns, the
  // highest ProbeSample::surface of the run so far and the time of its first
  // sample; written with the series (/envelope) and into each checkpoint, so
  // that a resumed run goes on from the checkpoint's envelope.
  SurfaceColumns env_cols_;
  std::vector<double> env_top_, env_time_;
  std::string env_material_;  // the material it follows ("" every fluid)
  double env_since_ = 0.0;    // its first sample's time (> 0: resumed from an older file)
};

std::string snapshotGroupName(int index);

}  // namespace slidewave
