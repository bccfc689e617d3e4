#pragma once
// Equations of state: the paper's linear eq. (9), p = c^2 (rho - rho0), and
// Tait's, p = B ((rho/rho0)^gamma - 1) with B = c^2 rho0 / gamma (Monaghan 1994),
// which has the same slope c^2 at rho0.
#include <cmath>
#include <limits>

#include "core/case.hpp"

namespace slidewave {

struct Eos {
  EosKind kind = EosKind::kLinear;
  double rho0 = 1000.0;
  double c2 = 1.0;  // c^2
  double gamma = 7.0;
  // Lowest pressure the material sustains (Material::pressureFloor: 0 for a
  // landslide material, which has no tensile strength, -101325 Pa for water).
  double p_min = -std::numeric_limits<double>::infinity();
  // With Numerics::stretch_below_pressure_floor, the lowest density, as a
  // fraction of rho0, that a particle in the bulk keeps (Simulation::step):
  // below the floor's density it records a stretch with the pressure at the
  // floor.
  static constexpr double kStretchedDensity = 0.9;

  double pressure(double rho) const {
    double p;
    if (kind == EosKind::kLinear) {
      p = c2 * (rho - rho0);
    } else {
      const double b = c2 * rho0 / gamma;
      p = b * (std::pow(rho / rho0, gamma) - 1.0);
    }
    return p > p_min ? p : p_min;
  }
  // Specific internal (elastic) energy, J/kg: the work of compression from
  // rho0, e(rho) = integral from rho0 to rho of p(r) / r^2 dr with p as
  // pressure() gives it (the floor included), so that de/dt = (p / rho^2)
  // drho/dt: with the continuity equation (8) and the symmetric pressure term
  // of (4) the pair terms exchange kinetic and internal energy exactly
  // (docs/physics.md, "Energy"). Zero at rho0, positive elsewhere where the
  // pressure has the sign of rho - rho0; below the floor's density it grows
  // as p_min (1/rho_f - 1/rho).
  //   linear: e = c^2 (ln(rho/rho0) + rho0/rho - 1)
  //   Tait:   e = (B/rho0) (((rho/rho0)^(gamma-1) - 1) / (gamma - 1) + rho0/rho - 1)
  double internalEnergy(double rho) const {
    const double rho_f = floorDensity();
    if (rho < rho_f) return compressionEnergy(rho_f) + p_min * (1.0 / rho_f - 1.0 / rho);
    return compressionEnergy(rho);
  }
  // The density at which pressure() reaches p_min (0 where it never does).
  double floorDensity() const {
    if (!(p_min > -std::numeric_limits<double>::infinity())) return 0.0;
    if (kind == EosKind::kLinear) return rho0 + p_min / c2;
    const double b = c2 * rho0 / gamma;
    return p_min > -b ? density(p_min) : 0.0;
  }
  double density(double p) const {
    if (kind == EosKind::kLinear) return rho0 + p / c2;
    const double b = c2 * rho0 / gamma;
    const double base = p / b + 1.0;
    return rho0 * std::pow(base > 0.0 ? base : 0.0, 1.0 / gamma);
  }

 private:
  // internalEnergy() without the floor, in forms that keep their digits near
  // rho0 (x = rho/rho0 - 1; the energy there is c^2 x^2 / 2).
  double compressionEnergy(double rho) const {
    const double x = (rho - rho0) / rho0;
    const double back = -x / (1.0 + x);  // rho0/rho - 1
    if (kind == EosKind::kLinear) return c2 * (std::log1p(x) + back);
    const double b = c2 * rho0 / gamma;
    return b / rho0 * (std::expm1((gamma - 1.0) * std::log1p(x)) / (gamma - 1.0) + back);
  }
};

}  // namespace slidewave
