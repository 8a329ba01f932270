//! The tables of a scenario file, one reader method each: `[leader]`, `[target]`, `[gate]`, `[field]`
//! with `[[obstacles]]`, `[robots]` (listed positions or a lattice), `[params]`.

use super::*;
use phaseswarm_core::gate::Gate;
use phaseswarm_core::scenes::LeaderPlacement;

impl Reader<'_> {
    /// `[leader]`: its index (given, or found from `placement` among `robots`), its waypoints
    /// and its cruise speed.
    pub(super) fn leader(
        &mut self,
        top: &Table<'_, '_>,
        robots: &[Vec2],
    ) -> Result<(usize, Vec<Vec2>, f64), ScenarioError> {
        // [leader]
        let v = self.required(
            top,
            "leader",
            "a [leader] table with `waypoints` and `cruise_speed`",
        )?;
        let lt = self.checked_table(
            "leader",
            v,
            &["index", "placement", "waypoints", "cruise_speed"],
        )?;
        let v = self.required(
            &lt,
            "waypoints",
            "the leader's path [[x, y], ...], at least two points",
        )?;
        let waypoints = self.points("leader.waypoints", v)?;
        let leader = match (lt.get("index"), lt.get("placement")) {
            (Some(_), Some(p)) => {
                return Err(self.err(
                    "leader.placement",
                    &p.span(),
                    "give `index` or `placement`, not both",
                ));
            }
            (Some(v), None) => self.count("leader.index", v)?,
            (None, Some(v)) => {
                let options = LeaderPlacement::ALL.map(|p| (p.name(), p));
                let placement = self.choice("leader.placement", v, "placement", &options)?;
                placement.leader(robots, &waypoints).ok_or_else(|| {
                    self.err(
                        "leader.placement",
                        &v.span(),
                        "needs robots and a first path leg of non-zero length",
                    )
                })?
            }
            (None, None) => 0,
        };
        let v = self.required(&lt, "cruise_speed", "the leader's cruise speed in m/s")?;
        let cruise_speed = self.number("leader.cruise_speed", v)?;
        Ok((leader, waypoints, cruise_speed))
    }

    /// `[target]`: the point and the radius.
    pub(super) fn target(&mut self, top: &Table<'_, '_>) -> Result<(Vec2, f64), ScenarioError> {
        // [target]
        let v = self.required(top, "target", "a [target] table with `point = [x, y]`")?;
        let tt = self.checked_table("target", v, &["point", "radius"])?;
        let target = self.point(
            "target.point",
            self.required(&tt, "point", "the target point [x, y]")?,
        )?;
        let target_radius = match tt.get("radius") {
            Some(v) => self.number("target.radius", v)?,
            None => 2.0,
        };
        Ok((target, target_radius))
    }

    /// `[gate]`, if present: the segment `from`–`to` whose crossings the run counts.
    pub(super) fn gate(&mut self, top: &Table<'_, '_>) -> Result<Option<Gate>, ScenarioError> {
        let Some(v) = top.get("gate") else {
            return Ok(None);
        };
        let gt = self.checked_table("gate", v, &["from", "to"])?;
        let from = self.point(
            "gate.from",
            self.required(&gt, "from", "one end of the gate [x, y]")?,
        )?;
        let to = self.point(
            "gate.to",
            self.required(&gt, "to", "the other end of the gate [x, y]")?,
        )?;
        Ok(Some(Gate::new(from, to)))
    }

    /// `[field]` (with its boundary walls unless `walls = false`) and `[[obstacles]]`: the
    /// corners, the walls flag, every obstacle, and how many came from the file.
    pub(super) fn field_and_obstacles(
        &mut self,
        top: &Table<'_, '_>,
    ) -> Result<(Vec2, Vec2, bool, Vec<Obstacle>, usize), ScenarioError> {
        // [field]
        let v = self.required(
            top,
            "field",
            "a [field] table with `min = [x, y]` and `max = [x, y]`",
        )?;
        let field = self.checked_table("field", v, &["min", "max", "walls"])?;
        let lo = self.point(
            "field.min",
            self.required(&field, "min", "the lower-left corner [x, y]")?,
        )?;
        let hi = self.point(
            "field.max",
            self.required(&field, "max", "the upper-right corner [x, y]")?,
        )?;
        let walls = match field.get("walls") {
            Some(v) => self.boolean("field.walls", v)?,
            None => true,
        };
        let mut obstacles = Vec::new();
        if walls {
            obstacles.extend(phaseswarm_core::scenes::field_walls(lo, hi));
        }

        // [[obstacles]]
        let mut file_obstacles = 0;
        if let Some(v) = top.get("obstacles") {
            let DeValue::Array(a) = v.get_ref() else {
                return Err(self.type_err("obstacles", v, "an array of tables ([[obstacles]])"));
            };
            for (k, item) in a.iter().enumerate() {
                obstacles.push(self.obstacle(k, item)?);
                file_obstacles += 1;
            }
        }
        Ok((lo, hi, walls, obstacles, file_obstacles))
    }

    /// `[robots]`: the start positions (listed or a lattice) and the jitter.
    pub(super) fn robots(
        &mut self,
        top: &Table<'_, '_>,
    ) -> Result<(Vec<Vec2>, f64), ScenarioError> {
        // [robots]
        let v = self.required(
            top,
            "robots",
            "a [robots] table with `positions` or `lattice`",
        )?;
        let rt = self.checked_table("robots", v, &["positions", "lattice", "jitter"])?;
        let robots = match (rt.get("positions"), rt.get("lattice")) {
            (Some(p), None) => self.points("robots.positions", p)?,
            (None, Some(l)) => {
                // Errors on generated positions point at the lattice.
                self.locs.insert("robots.positions", self.line(&l.span()));
                self.lattice(l)?
            }
            (Some(p), Some(l)) => {
                let later = if p.span().start > l.span().start {
                    p
                } else {
                    l
                };
                return Err(self.err(
                    "robots",
                    &later.span(),
                    "give exactly one of `positions` and `lattice`, not both",
                ));
            }
            (None, None) => {
                return Err(self.err(
                    "robots",
                    &rt.span,
                    "needs exactly one of `positions = [[x, y], ...]` and `lattice = { kind, origin, count, columns, spacing }`, found neither",
                ));
            }
        };
        let jitter = match rt.get("jitter") {
            Some(v) => self.number("robots.jitter", v)?,
            None => 0.0,
        };
        Ok((robots, jitter))
    }

    /// `[params]`: overrides of the Table 1 defaults, each checked by `ModelParams::set`.
    pub(super) fn params(&mut self, top: &Table<'_, '_>) -> Result<ModelParams, ScenarioError> {
        // [params]
        let mut params = ModelParams::default();
        if let Some(v) = top.get("params") {
            let DeValue::Table(t) = v.get_ref() else {
                return Err(self.type_err("params", v, "a table of parameter overrides"));
            };
            for (k, v) in entries(t) {
                let key = format!("params.{}", k.get_ref());
                self.locs.insert(&key, self.line(&k.span()));
                let x = self.number(&key, v)?;
                params.set(k.get_ref(), x).map_err(|e| {
                    let span = if matches!(e, ParamError::Unknown { .. }) {
                        k.span()
                    } else {
                        v.span()
                    };
                    self.err(&key, &span, e.to_string())
                })?;
            }
        }
        Ok(params)
    }

    /// `robots.lattice = { kind, origin, count, columns, spacing }`.
    pub(super) fn lattice(&mut self, v: &Value<'_>) -> Result<Vec<Vec2>, ScenarioError> {
        let t = self.checked_table(
            "robots.lattice",
            v,
            &["kind", "origin", "count", "columns", "spacing"],
        )?;
        let kind = self.choice(
            "robots.lattice.kind",
            self.required(&t, "kind", "\"hexagonal\" or \"square\"")?,
            "lattice kind",
            &[
                ("hexagonal", LatticeKind::Hexagonal),
                ("square", LatticeKind::Square),
            ],
        )?;
        let origin = self.point(
            "robots.lattice.origin",
            self.required(&t, "origin", "the first point [x, y]")?,
        )?;
        let at_least_one = |r: &Self, key: &str, v: &Value<'_>| -> Result<usize, ScenarioError> {
            let n = r.count(key, v)?;
            if n == 0 {
                Err(r.err(key, &v.span(), "must be at least 1"))
            } else {
                Ok(n)
            }
        };
        let v = self.required(&t, "count", "the number of robots (>= 1)")?;
        let count = at_least_one(self, "robots.lattice.count", v)?;
        if count > phaseswarm_core::scenario::MAX_ROBOTS {
            return Err(self.err(
                "robots.lattice.count",
                &v.span(),
                format!(
                    "{count} robots; at most {} are supported",
                    phaseswarm_core::scenario::MAX_ROBOTS
                ),
            ));
        }
        let v = self.required(&t, "columns", "the number of robots per row (>= 1)")?;
        let columns = at_least_one(self, "robots.lattice.columns", v)?;
        let v = self.required(&t, "spacing", "the lattice spacing in m (> 0)")?;
        let spacing = self.number("robots.lattice.spacing", v)?;
        if !(spacing.is_finite() && spacing > 0.0) {
            return Err(self.err(
                "robots.lattice.spacing",
                &v.span(),
                format!("must be a finite number > 0, got {spacing}"),
            ));
        }
        Ok(lattice(kind, origin, count, columns, spacing))
    }

    /// Element `k` of `[[obstacles]]`, validated.
    pub(super) fn obstacle(&mut self, k: usize, v: &Value<'_>) -> Result<Obstacle, ScenarioError> {
        let key = format!("obstacles[{k}]");
        self.locs.insert(&key, self.line(&v.span()));
        let DeValue::Table(t) = v.get_ref() else {
            return Err(self.type_err(
                &key,
                v,
                "a table with `type = \"rect\" | \"polygon\" | \"circle\" | \"segment\"`",
            ));
        };
        let pre = Table {
            path: key.clone(),
            span: v.span(),
            entries: entries(t),
        };
        let tv = self.required(
            &pre,
            "type",
            &format!("one of: {}", OBSTACLE_TYPES.join(", ")),
        )?;
        let types: Vec<(&str, &str)> = OBSTACLE_TYPES.iter().map(|t| (*t, *t)).collect();
        let kind = self.choice(&format!("{key}.type"), tv, "obstacle type", &types)?;
        let o = match kind {
            "rect" => {
                let t = self.check_table(&key, v.span(), t, &["type", "min", "max"])?;
                let min = self.point(
                    &t.key("min"),
                    self.required(&t, "min", "the lower-left corner [x, y]")?,
                )?;
                let max = self.point(
                    &t.key("max"),
                    self.required(&t, "max", "the upper-right corner [x, y]")?,
                )?;
                Obstacle::Rect { min, max }
            }
            "polygon" => {
                let t = self.check_table(&key, v.span(), t, &["type", "vertices"])?;
                let vv = self.required(
                    &t,
                    "vertices",
                    "the vertices [[x, y], ...] of a convex polygon",
                )?;
                Obstacle::Polygon {
                    vertices: self.points(&t.key("vertices"), vv)?,
                }
            }
            "circle" => {
                let t = self.check_table(&key, v.span(), t, &["type", "center", "radius"])?;
                let center = self.point(
                    &t.key("center"),
                    self.required(&t, "center", "the centre [x, y]")?,
                )?;
                let radius = self.number(
                    &t.key("radius"),
                    self.required(&t, "radius", "the radius in m (> 0)")?,
                )?;
                Obstacle::Circle { center, radius }
            }
            _ => {
                let t = self.check_table(&key, v.span(), t, &["type", "a", "b"])?;
                let a = self.point(&t.key("a"), self.required(&t, "a", "one end [x, y]")?)?;
                let b = self.point(&t.key("b"), self.required(&t, "b", "the other end [x, y]")?)?;
                Obstacle::Segment { a, b }
            }
        };
        o.validated().map_err(|e| {
            // Point at the offending key's line where there is one; the key path stays the
            // obstacle's.
            let at = match &e {
                ObstacleError::BadRadius(_) => format!("{key}.radius"),
                ObstacleError::EmptyRect(..) => format!("{key}.max"),
                ObstacleError::DegenerateSegment => format!("{key}.b"),
                ObstacleError::TooFewVertices(_) => format!("{key}.vertices"),
                ObstacleError::NotConvex(i) => format!("{key}.vertices[{i}]"),
                ObstacleError::NonFinite => key.clone(),
            };
            let mut err = self.err(&key, &v.span(), format!("invalid {kind}: {e}"));
            err.line = self.locs.find(&at).or(err.line);
            err
        })
    }
}
