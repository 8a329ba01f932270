//! `[faults]`: the fault models' sub-tables (`[faults.noise]`, `[faults.input_limit]`, …) and
//! `profile`, every key set through [`Faults::set`], the one setter the command line and sweeps
//! use as well.

use super::*;
use phaseswarm_core::faults::{FaultValue, Faults};

impl Reader<'_> {
    /// `[faults]` and its sub-tables; absent: everything off.
    pub(super) fn faults(&mut self, top: &Table<'_, '_>) -> Result<Faults, ScenarioError> {
        let mut faults = Faults::default();
        let Some(v) = top.get("faults") else {
            return Ok(faults);
        };
        let allowed: Vec<&str> = Faults::TABLES
            .iter()
            .chain(Faults::TOP_KEYS)
            .copied()
            .collect();
        let ft = self.checked_table("faults", v, &allowed)?;
        for (k, sub) in &ft.entries {
            let table: &str = k.get_ref();
            if Faults::TOP_KEYS.contains(&table) {
                // `profile`: order-independent (Faults::set replays the explicit keys).
                let value = self.fault_value(&format!("faults.{table}"), sub)?;
                faults
                    .set(table, value)
                    .map_err(|e| self.err(&e.key, &sub.span(), e.reason))?;
                continue;
            }
            let allowed = Faults::keys_of(table);
            let st = self.checked_table(&format!("faults.{table}"), sub, &allowed)?;
            for (key, val) in &st.entries {
                let name = format!("{table}.{}", key.get_ref());
                let value = self.fault_value(&format!("faults.{name}"), val)?;
                faults
                    .set(&name, value)
                    .map_err(|e| self.err(&e.key, &val.span(), e.reason))?;
            }
        }
        Ok(faults)
    }

    /// A fault key's value: a number, a string, a boolean or a list of numbers.
    fn fault_value(&self, key: &str, v: &Value<'_>) -> Result<FaultValue, ScenarioError> {
        Ok(match v.get_ref() {
            DeValue::Float(_) | DeValue::Integer(_) => FaultValue::Number(self.number(key, v)?),
            DeValue::String(s) => FaultValue::Text(s.to_string()),
            DeValue::Boolean(b) => FaultValue::Bool(*b),
            DeValue::Array(a) => FaultValue::List(
                a.iter()
                    .map(|x| self.number(key, x))
                    .collect::<Result<_, _>>()?,
            ),
            _ => return Err(self.type_err(key, v, "a number, a string or true/false")),
        })
    }
}
