#pragma once
// The last line of defence of the terrain walls: a fluid particle found more
// than one spacing behind a terrain line after the drift is put back.
//
// Terrain walls are layers of wall particles behind the line (case_builder's
// addWallParticles); the fluid is held off them by the pressure term of
// eq. (4) alone, as the paper's walls are. Where the pressure is low - a thin,
// fast jet falling onto a bank, a bore's tongue - a particle can get between
// the wall particles, and once surrounded by them nothing pulls it out: it
// sinks through the band and out of the domain (before 2026-12-21, 54
// particles of a breaking wave on a 1:19.85 beach; in Pontesei, water of the
// overtopping jet falling back on the opposite bank at 26 s, 3 particles more
// than 1.6 dx deep). Every step, after the drift, a fluid particle whose
// signed distance to a terrain line is below -dx (it has passed the middle
// of the first layer of wall particles) is mirrored through the plane at -dx
// along the line's normal, its velocity into the ground reversed, like a
// particle crossing a mirror side of the box (Box::enforce), and counted
// (BoxCounters::ground_returns). Left alone: fluid less deep (the staircase
// of the wall lattice lets it into notches up to about 0.7 dx behind a
// line), and fluid nearer the plane across an end of the line than the line
// itself, which came into the band through its end, not through the line:
// water falling down the far side of a rim where a profile ends (mirrored
// through the line it would be thrown back over the rim).
// With several lines a particle's depth is that into the solid they bound:
// the least of its depths behind the lines it is behind and within the solid
// of (TerrainLine::solid; a dam's two faces bound a solid as thick as the
// dam), and it leaves through that nearest face. Before 2026-12-24 the guard
// took the deepest line: water that had overtopped a dam and ran down its
// downstream face, behind the upstream face by more than the dam's
// thickness, was put back upstream of the dam (22,539 times in a 60 s run).
// The ground's solid is unbounded: with the ground alone nothing changed.
// A resolved flow should not need it; the count in a run's summary says when
// one did.
//
// Cost: the test of a particle is a bilinear read of the lines' signed
// distance on a raster of step dx/2 (built once; the terrain does not move),
// stored in tiles only along the lines (a survey profile kilometres long at
// a fine dx does not need a raster of the whole valley), and only where the
// raster falls below -0.6 dx: the rest of the water costs one read of a
// tile index. Only a particle the raster puts below -0.6 dx (within 0.4 dx
// of the -dx plane) is tested against the lines themselves (sideOfLine).
// Each particle is handled on its own, so the result does not depend on the
// thread count.
#include <cstdint>
#include <vector>

#include "boundaries/box.hpp"
#include "core/case.hpp"
#include "core/particles.hpp"

namespace slidewave {

class TerrainGuard {
 public:
  TerrainGuard() = default;
  // The terrain lines of c (none: the guard does nothing), with c's dx and
  // domain (the raster covers the lines' bounding box and a margin).
  explicit TerrainGuard(const Case& c);

  // Puts back the fluid particles found deeper than dx behind a line;
  // returns how many (also added to counters.ground_returns).
  std::int64_t enforce(ParticleSet& ps, BoxCounters& counters) const;

  // The raster's signed distance at (x, z), bilinear, negative behind the
  // terrain; 2 dx where no tile is kept: away from every line, and where
  // the raster is nowhere below -0.6 dx in the tile (no particle there is
  // tested against the lines). For tests.
  double rasterDistance(double x, double z) const;

 private:
  // Nodes per side of a tile's cells; a tile stores kTile + 1 nodes per
  // side, so that the four corners of every cell are in one tile.
  static constexpr long kTile = 8;
  static constexpr long kTileNodes = (kTile + 1) * (kTile + 1);
  // A terrain line and the outward directions along its end segments (the
  // normals of the planes across its ends, for nearerAnEnd).
  struct Line {
    std::vector<Vec> points;
    Vec out_first = Vec::Zero(), out_last = Vec::Zero();
    double solid = 0.0;  // TerrainLine::solid
  };
  std::vector<Line> lines_;
  double dx_ = 0.0;
  double x0_ = 0.0, z0_ = 0.0, inv_ = 1.0;  // raster origin and 1 / step
  long cells_x_ = 0, cells_z_ = 0;          // raster cells
  long tiles_x_ = 0, tiles_z_ = 0;
  double far_ = 0.0;                // the value away from every line
  double suspect_ = 0.0;            // below it the lines themselves are asked
  std::vector<std::int32_t> tile_;  // per tile: its first node in sd_, or -1 (far)
  std::vector<float> sd_;           // the tiles' nodes, each tile row-major
};

}  // namespace slidewave
