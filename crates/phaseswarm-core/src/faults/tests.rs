//! Unit tests of [`super::Faults`]: the setter, the checks, the key tables and the profile.

use super::*;
use crate::faults::noise::GAUSSIAN_MARGIN_SIGMAS;
use crate::qp::InputLimit;

#[test]
fn defaults_are_off_and_valid() {
    let f = Faults::default();
    assert!(f.is_off() && f.is_default());
    f.validate().unwrap();
    assert_eq!(f.noise.margin_bounds(), None);
    assert_eq!(f.input_limit.limit_set().unwrap(), None);
}

#[test]
fn set_checks_key_type_and_range() {
    let mut f = Faults::default();
    f.set("noise.model", FaultValue::Text("gaussian".into()))
        .unwrap();
    f.set("noise.position", FaultValue::Number(0.02)).unwrap();
    f.set("noise.margin", FaultValue::Bool(true)).unwrap();
    f.set("input_limit.u_max", FaultValue::Number(20.0))
        .unwrap();
    f.set("input_limit.shape", FaultValue::parse("box"))
        .unwrap();
    f.set("input_limit.sides", FaultValue::parse("8")).unwrap();
    assert_eq!(f.noise.model, NoiseModel::Gaussian);
    assert_eq!(f.noise.position, 0.02);
    assert_eq!(
        f.noise.margin_bounds().unwrap().position,
        GAUSSIAN_MARGIN_SIGMAS * 0.02
    );
    assert_eq!(f.input_limit.limit(), InputLimit::Box { u_max: 20.0 });
    assert_eq!(f.input_limit.sides, 8);
    assert!(!f.is_off());
    f.validate().unwrap();

    let e = f
        .set("noise.model", FaultValue::Text("pink".into()))
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "faults.noise.model: expected \"none\", \"uniform\" or \"gaussian\", got \"pink\""
    );
    let e = f
        .set("noise.position", FaultValue::Number(-1.0))
        .unwrap_err();
    assert_eq!(e.key, "faults.noise.position");
    let e = f.set("noise.margin", FaultValue::Number(1.0)).unwrap_err();
    assert_eq!(
        e.to_string(),
        "faults.noise.margin: expected true or false, got the number 1"
    );
    let e = f.set("noise.colour", FaultValue::Number(1.0)).unwrap_err();
    assert!(e.to_string().starts_with(
        "faults.noise.colour: unknown fault key `noise.colour` (known: faults.noise.model,"
    ));
    assert!(f.set("input_limit.u_max", FaultValue::Number(0.0)).is_err());
    assert!(f.set("input_limit.sides", FaultValue::Number(2.0)).is_err());
    assert!(f.set("input_limit.sides", FaultValue::Number(6.5)).is_err());
    f.set("input_limit.u_max", FaultValue::parse("inf"))
        .unwrap();
    assert!(!f.input_limit.is_on());
}

#[test]
fn validate_names_the_key() {
    let mut f = Faults::default();
    f.noise.velocity = f64::NAN;
    assert_eq!(f.validate().unwrap_err().key, "faults.noise.velocity");
    let mut f = Faults::default();
    f.input_limit.sides = 1;
    assert_eq!(f.validate().unwrap_err().key, "faults.input_limit.sides");
    let mut f = Faults::default();
    f.input_limit.u_max = -3.0;
    assert_eq!(f.validate().unwrap_err().key, "faults.input_limit.u_max");
}

#[test]
fn keys_of_tables() {
    assert_eq!(
        Faults::keys_of("noise"),
        ["model", "position", "velocity", "obstacle", "margin"]
    );
    assert_eq!(Faults::keys_of("input_limit"), ["u_max", "shape", "sides"]);
    assert_eq!(
        Faults::keys_of("messages"),
        ["loss", "delay", "timeout", "predict"]
    );
    assert_eq!(
        Faults::keys_of("failures"),
        [
            "mode", "time", "count", "robots", "leader", "takeover", "rate"
        ]
    );
    assert_eq!(
        Faults::keys_of("actuation"),
        ["disturbance", "mass_scale", "damping_scale", "margin"]
    );
    for k in Faults::KEYS {
        match k.key.split_once('.') {
            Some((table, _)) => assert!(Faults::TABLES.contains(&table)),
            None => assert!(Faults::TOP_KEYS.contains(&k.key)),
        }
    }
}

/// The profile sets its documented values, explicit keys override it in either order, and
/// a bad profile is an error naming the key.
#[test]
fn profile_then_explicit_keys_in_any_order() {
    let field = {
        let mut f = Faults::default();
        f.set("profile", FaultValue::parse("field")).unwrap();
        f
    };
    assert_eq!(field.noise.position, 0.01);
    assert!(field.noise.margin && field.actuation.margin);
    assert_eq!(field.actuation.disturbance, 0.2);
    assert_eq!(field.actuation.mass_scale, [0.95, 1.05]);
    assert_eq!((field.messages.delay, field.messages.loss), (2, 0.1));
    assert_eq!((field.failures.count, field.failures.rate), (1, 0.02));
    field.validate().unwrap();
    assert!(!field.is_off());
    let keys = [
        ("actuation.disturbance", FaultValue::Number(0.5)),
        ("failures.time", FaultValue::Number(30.0)),
        ("noise.margin", FaultValue::Bool(false)),
    ];
    let mut before = Faults::default();
    for (k, v) in &keys {
        before.set(k, v.clone()).unwrap();
    }
    before.set("profile", FaultValue::parse("field")).unwrap();
    let mut after = Faults::default();
    after.set("profile", FaultValue::parse("field")).unwrap();
    for (k, v) in &keys {
        after.set(k, v.clone()).unwrap();
    }
    assert_eq!(before, after);
    assert_eq!(after.actuation.disturbance, 0.5);
    assert_eq!(
        (after.failures.time, after.failures.rate),
        (Some(30.0), 0.0)
    );
    assert!(!after.noise.margin && after.actuation.margin);
    after.validate().unwrap();
    let e = after.set("profile", FaultValue::parse("lab")).unwrap_err();
    assert_eq!(
        e.to_string(),
        "faults.profile: expected \"none\" or \"field\", got the string \"lab\""
    );
    // `failures.count = 0` over the profile: no failures, in either order.
    for order in [[0, 1], [1, 0]] {
        let mut f = Faults::default();
        let steps = [
            ("profile", FaultValue::parse("field")),
            ("failures.count", FaultValue::Number(0.0)),
        ];
        for i in order {
            f.set(steps[i].0, steps[i].1.clone()).unwrap();
        }
        assert!(!f.failures.is_active(), "{order:?}");
        f.set("failures.rate", FaultValue::Number(0.05)).unwrap();
        assert_eq!(f.failures.rate, 0.05);
        f.set("profile", FaultValue::parse("field")).unwrap();
        assert_eq!((f.failures.count, f.failures.rate), (0, 0.05));
    }
    let mut f = Faults::default();
    f.set("failures.rate", FaultValue::Number(0.05)).unwrap();
    f.set("failures.count", FaultValue::Number(0.0)).unwrap();
    f.set("profile", FaultValue::parse("field")).unwrap();
    assert_eq!((f.failures.count, f.failures.rate), (0, 0.05));
    let mut none = Faults::default();
    none.set("profile", FaultValue::parse("none")).unwrap();
    assert!(none.is_off());
}
