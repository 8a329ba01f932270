//! The formats of a run directory's CSV files, which `crate::output` writes and
//! `crate::rundir` reads back.

/// Header of `series.csv`.
pub const SERIES_HEADER: &str =
    "t,min_pair_distance,min_obstacle_clearance,center_distance,mean_speed,followers_ahead";
/// Header of `trajectories.csv`.
pub const TRAJECTORY_HEADER: &str = "t,robot,role,x,y,vx,vy,phase,ux,uy,qp";
