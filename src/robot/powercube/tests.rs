use proptest::prelude::*;

use super::*;

fn m3() -> ModuleId {
    ModuleId::new(3).unwrap()
}

#[test]
fn the_step_vector_of_the_protocol_notes() {
    // "module 3 to 0.5 rad in 100 ms": 0x0E3 [0B 06 00 00 00 3F 64 00].
    let m = Message::Command(
        m3(),
        Command::Move {
            motion: Motion::FStep { pos: 0.5, ms: 100 },
            ack: false,
        },
    );
    let f = encode(&m);
    assert_eq!(f.raw_id(), 0x0E3);
    assert_eq!(f.bytes(), &[0x0B, 0x06, 0x00, 0x00, 0x00, 0x3F, 0x64, 0x00]);
    assert_eq!(decode(&f), Ok(m));
    // Module 21 uses 0x0F5 / 0x0D5 / 0x0B5.
    let m21 = ModuleId::new(21).unwrap();
    assert_eq!(
        encode(&Message::Command(m21, Command::Reset)).raw_id(),
        0x0F5
    );
    assert_eq!(
        encode(&Message::Command(m21, Command::Get(Param::CubeState))).raw_id(),
        0x0D5
    );
    assert_eq!(encode(&Message::Reply(m21, Reply::Reset)).raw_id(), 0x0B5);
}

#[test]
fn broadcasts() {
    let halt = encode(&Message::Broadcast(Broadcast::HaltAll));
    assert_eq!(halt.to_string(), "0x100 [02]");
    let start = encode(&Message::Broadcast(Broadcast::StartMotion));
    assert_eq!(start.to_string(), "0x100 [0F]");
    let baud = encode(&Message::Broadcast(Broadcast::SetBaud(Baud::M1)));
    assert_eq!(baud.to_string(), "0x100 [09 03]");
}

#[test]
fn every_number_maps_back() {
    for &p in Param::ALL {
        assert_eq!(Param::from_id(p.id()), Some(p));
    }
    assert_eq!(Param::ALL.len(), 26);
    for k in MotionKind::ALL {
        for ack in [false, true] {
            assert_eq!(MotionKind::from_mode(k.mode(ack)), Some((k, ack)));
        }
    }
    for b in [Baud::K125, Baud::K250, Baud::K500, Baud::M1] {
        assert_eq!(Baud::from_id(b.id()), Some(b));
    }
    assert_eq!(
        CubeState(0x1 | 0x8 | 0x10).to_string(),
        "ERROR|POWERFAULT|TOW_ERROR"
    );
    assert_eq!(CubeState(0).to_string(), "none");
    assert!(CubeState(wire::state::HOME_OK).short().0 & wire::short::NOT_OK == 0);
    assert!(CubeState(0).short().has(ShortState::NOT_OK));
    assert!(
        CubeState(wire::state::HOME_OK | wire::state::HALTED)
            .short()
            .has(ShortState::NOT_OK)
    );
    assert!(Dio(0x21).input(0) && Dio(0x21).output(1) && !Dio(0x21).input(1));
}

#[test]
fn malformed_frames_are_errors() {
    let f = |id: u16, d: &[u8]| CanFrame::standard(id, d).unwrap();
    let cases: Vec<(CanFrame, &str)> = vec![
        (f(0x0E3, &[]), "empty"),
        (
            f(0x0E3, &[0x0B, 0x06, 0, 0, 0, 0x3F]),
            "6 bytes, expected 8",
        ),
        (
            f(0x0E3, &[0x0B, 0x77, 0, 0, 0, 0]),
            "unknown motion mode 0x77",
        ),
        (f(0x0E3, &[0x55]), "unknown command 0x55"),
        (
            f(0x0E3, &[0x08, 0x99, 0, 0, 0, 0]),
            "unknown parameter 0x99",
        ),
        (f(0x0E3, &[0x08, 0x3C, 0, 0]), "4 bytes, expected 6"),
        (f(0x0E3, &[0x00, 0x00]), "2 bytes, expected 1"),
        (f(0x0C3, &[0x0A]), "1 bytes, expected 2"),
        (f(0x0C3, &[0x00]), "unknown command"),
        (f(0x0A3, &[0x0A, 0x27, 1, 2]), "expected 6"),
        (f(0x0A3, &[0x0B, 0x10, 0, 0]), "expected 8"),
        (f(0x0E0, &[0x00]), "not used"),
        (f(0x200, &[0x00]), "not used"),
        (f(0x100, &[0x33]), "unknown command 0x33"),
        (f(0x100, &[0x09, 0x07]), "unknown parameter 0x07"),
        (
            CanFrame::extended(0x0E3, &[0]).unwrap(),
            "not a PowerCube frame",
        ),
        (
            CanFrame::remote(0x0E3, false, 1).unwrap(),
            "not a PowerCube frame",
        ),
    ];
    for (frame, want) in cases {
        let e = decode(&frame).expect_err(&frame.to_string());
        assert!(e.to_string().contains(want), "{frame}: {e}");
    }
}

#[test]
fn a_session_refuses_replies_from_modules_never_addressed() {
    let mut s = Session::default();
    let ack = encode(&Message::Reply(m3(), Reply::Reset));
    assert!(matches!(
        s.decode(&ack),
        Err(DecodeError::Unaddressed { module: 3, .. })
    ));
    s.sent(&Message::Broadcast(Broadcast::HaltAll));
    assert!(
        s.decode(&ack).is_err(),
        "a broadcast addresses nobody in particular"
    );
    s.sent(&Message::Command(m3(), Command::Reset));
    assert_eq!(s.decode(&ack), Ok(Message::Reply(m3(), Reply::Reset)));
}

fn finite() -> impl Strategy<Value = f32> {
    prop::num::f32::NORMAL | prop::num::f32::ZERO | prop::num::f32::SUBNORMAL
}

fn value_of(kind: ValueKind) -> BoxedStrategy<Value> {
    match kind {
        ValueKind::U8 => any::<u8>().prop_map(Value::U8).boxed(),
        ValueKind::U16 => any::<u16>().prop_map(Value::U16).boxed(),
        ValueKind::U32 => any::<u32>().prop_map(Value::U32).boxed(),
        ValueKind::I32 => any::<i32>().prop_map(Value::I32).boxed(),
        ValueKind::F32 => finite().prop_map(Value::F32).boxed(),
        ValueKind::PosStateDio => (finite(), any::<u8>(), any::<u8>())
            .prop_map(|(pos, s, d)| Value::PosStateDio {
                pos,
                state: ShortState(s),
                dio: Dio(d),
            })
            .boxed(),
    }
}

fn param_value() -> impl Strategy<Value = ParamValue> {
    prop::sample::select(Param::ALL.to_vec())
        .prop_flat_map(|p| value_of(p.kind()).prop_map(move |v| ParamValue::new(p, v).unwrap()))
}

fn motion() -> impl Strategy<Value = Motion> {
    prop_oneof![
        finite().prop_map(|pos| Motion::FRamp { pos }),
        (finite(), any::<u16>()).prop_map(|(pos, ms)| Motion::FStep { pos, ms }),
        finite().prop_map(|vel| Motion::FVel { vel }),
        finite().prop_map(|amps| Motion::FCur { amps }),
        any::<i32>().prop_map(|ticks| Motion::IRamp { ticks }),
        (any::<i32>(), any::<u16>()).prop_map(|(ticks, ms)| Motion::IStep { ticks, ms }),
        any::<i32>().prop_map(|ticks| Motion::IVel { ticks }),
        any::<i16>().prop_map(|digits| Motion::ICur { digits }),
    ]
}

fn module() -> impl Strategy<Value = ModuleId> {
    (1u8..=31).prop_map(|i| ModuleId::new(i).unwrap())
}

fn message() -> impl Strategy<Value = Message> {
    let command = prop_oneof![
        Just(Command::Reset),
        Just(Command::Home),
        Just(Command::Halt),
        Just(Command::RecalcPid),
        Just(Command::SaveParams),
        param_value().prop_map(Command::Set),
        prop::sample::select(Param::ALL.to_vec()).prop_map(Command::Get),
        (motion(), any::<bool>()).prop_map(|(motion, ack)| Command::Move { motion, ack }),
    ];
    let broadcast = prop_oneof![
        Just(Broadcast::ResetAll),
        Just(Broadcast::HomeAll),
        Just(Broadcast::HaltAll),
        Just(Broadcast::WatchdogRefresh),
        Just(Broadcast::SavePos),
        Just(Broadcast::StartMotion),
        prop::sample::select(vec![Baud::K125, Baud::K250, Baud::K500, Baud::M1])
            .prop_map(Broadcast::SetBaud),
    ];
    let kind = prop::sample::select(MotionKind::ALL.to_vec());
    let reply = prop_oneof![
        Just(Reply::Reset),
        Just(Reply::Home),
        Just(Reply::Halt),
        Just(Reply::RecalcPid),
        Just(Reply::SaveParams),
        prop::sample::select(Param::ALL.to_vec()).prop_map(Reply::SetAck),
        param_value().prop_map(Reply::Value),
        kind.clone().prop_map(Reply::MotionAck),
        (kind, finite(), any::<u8>(), any::<u8>()).prop_map(|(kind, pos, s, d)| {
            Reply::MotionState {
                kind,
                pos,
                state: ShortState(s),
                dio: Dio(d),
            }
        }),
    ];
    prop_oneof![
        (module(), command).prop_map(|(m, c)| Message::Command(m, c)),
        broadcast.prop_map(Message::Broadcast),
        (module(), reply).prop_map(|(m, r)| Message::Reply(m, r)),
        (module(), any::<[u8; 8]>(), 0u8..=8).prop_map(|(m, mut d, n)| {
            d[usize::from(n)..].fill(0);
            Message::State(m, d, n)
        }),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn encode_then_decode_is_the_identity(m in message()) {
        let f = encode(&m);
        prop_assert_eq!(decode(&f), Ok(m));
        prop_assert_eq!(encode(&decode(&f).unwrap()), f);
    }

    #[test]
    fn any_frame_decodes_without_panicking(
        id in 0u32..0x800,
        data in prop::collection::vec(any::<u8>(), 0..=8),
        ext in any::<bool>(),
    ) {
        let f = if ext {
            CanFrame::extended(id, &data).unwrap()
        } else {
            CanFrame::standard(id as u16, &data).unwrap()
        };
        let session = Session::default();
        match decode(&f) {
            // Whatever decodes as a command encodes back to the same bytes.
            Ok(m @ (Message::Command(..) | Message::Broadcast(_))) => {
                prop_assert_eq!(encode(&m), f);
            }
            Ok(Message::Reply(..) | Message::State(..)) => {
                // Never addressed: the session refuses it.
                let refused = matches!(session.decode(&f), Err(DecodeError::Unaddressed { .. }));
                prop_assert!(refused);
            }
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}
