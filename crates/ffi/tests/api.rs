//! The C API called from Rust as C would call it: status codes, field names, NULL and
//! uninitialised storage, NaN inputs, and one sample of the paper's adaptive controller
//! against numbers computed by hand.

use std::ffi::CStr;
use std::mem::MaybeUninit;
use std::ptr;

use pmsm_ffi::*;

fn name(f: PmsmField) -> &'static str {
    // SAFETY: pmsm_field_name returns a static NUL-terminated string, never NULL.
    unsafe { CStr::from_ptr(pmsm_field_name(f as u16)) }.to_str().unwrap()
}

fn smc(cfg: &PmsmSmcConfig, ts: f32) -> (Box<MaybeUninit<PmsmSmc>>, PmsmInitResult) {
    let mut s = Box::new(MaybeUninit::<PmsmSmc>::uninit());
    // SAFETY: valid pointers to a storage and a config.
    let r = unsafe { pmsm_smc_init(s.as_mut_ptr(), cfg, ts) };
    (s, r)
}

#[test]
fn paper_adaptive_first_two_samples_by_hand() {
    let (mut s, r) = smc(&pmsm_smc_config_paper_adaptive(), 1e-4);
    assert_eq!(r, PmsmInitResult::OK);
    // θ_d = 1, θ = 0, ω = 2: s = C e + ė = 100·1 − 2 = 98 rad/s (eq. 38);
    // u_eq = (Ĵ/K̂t)·C·(0 − 2) + (B̂/K̂t)·2 = −0.3921569 + 0.0002763 = −0.3918806 A (eq. 39);
    // Ê(0) = 0 so u_sw = 0; K₃ s = 5·98 = 490 A; u = 489.6081 A (eq. 42).
    let rf = PmsmReference { theta: 1.0, omega: 0.0, alpha: 0.0 };
    let m = PmsmMeasurement { theta: 0.0, omega: 2.0, ..Default::default() };
    let mut out = PmsmOutput::default();
    // SAFETY: valid pointers; the storage was initialised.
    assert_eq!(unsafe { pmsm_smc_update(s.as_mut_ptr(), &rf, &m, &mut out) }, PmsmStatus::Ok);
    assert_eq!((out.s, out.e_hat, out.u_sw, out.u_ks), (98.0, 0.0, 0.0, 490.0));
    assert!((out.u_eq - -0.391_880_6).abs() < 1e-6, "{}", out.u_eq);
    assert!((out.iq_ref - 489.608_1).abs() < 1e-3, "{}", out.iq_ref);
    assert_eq!((out.fault, out.saturated), (0, 0));
    assert!(out.p.is_nan());
    // Ê(1) = ts·(K̂t/Ĵ)/γ·|s| = 1e-4·510/2000·98 = 2.499e-3 A (eq. 35, forward Euler).
    // SAFETY: as above.
    unsafe { pmsm_smc_update(s.as_mut_ptr(), &rf, &m, &mut out) };
    assert!((out.e_hat - 2.499e-3).abs() < 1e-7, "{}", out.e_hat);
    assert!((out.u_sw - 2.499e-3).abs() < 1e-7);
    // reset: Ê back to 0.
    // SAFETY: as above.
    assert_eq!(unsafe { pmsm_smc_reset(s.as_mut_ptr()) }, PmsmStatus::Ok);
    // SAFETY: as above.
    unsafe { pmsm_smc_update(s.as_mut_ptr(), &rf, &m, &mut out) };
    assert_eq!(out.e_hat, 0.0);
}

#[test]
fn implicit_switching_by_hand() {
    let mut cfg = pmsm_smc_config_paper_adaptive();
    (cfg.switching.kind, cfg.switching.q, cfg.k) = (PMSM_SWITCHING_IMPLICIT, 1.0, 0.0);
    let (mut s, r) = smc(&cfg, 1e-4);
    assert_eq!(r, PmsmInitResult::OK);
    // θ_d = 0, θ = −1e-4, ω = 0: s = 100·1e-4 = 0.01 rad/s, ė = 0, u_eq = 0 (eq. 39 at rest).
    // Predicted ŝ = s (K = 0); u_sw = ŝ/(b̂h), b̂ = 0.6732/1.32e-3 = 510, h = 1e-4·(1 + 0.005):
    // 0.01/0.051255 = 0.195103 A, inside ±Q = ±1 (the projection's linear part).
    let rf = PmsmReference { theta: 0.0, omega: 0.0, alpha: 0.0 };
    let m = PmsmMeasurement { theta: -1e-4, omega: 0.0, ..Default::default() };
    let mut out = PmsmOutput::default();
    // SAFETY: valid pointers; the storage was initialised.
    assert_eq!(unsafe { pmsm_smc_update(s.as_mut_ptr(), &rf, &m, &mut out) }, PmsmStatus::Ok);
    assert!((out.u_sw - 0.195_103).abs() < 1e-5, "{}", out.u_sw);
    assert!((out.iq_ref - out.u_sw).abs() < 1e-6, "{}", out.iq_ref);
    assert!(out.e_hat.is_nan());
    cfg.switching.q = -1.0;
    let r = smc(&cfg, 1e-4).1;
    assert_eq!((r.status, name(r.field)), (PmsmStatus::Negative, "switching.q"));
}

#[test]
fn bad_values_name_the_field_and_leave_the_storage_uninitialised() {
    let mut cfg = pmsm_smc_config_paper_adaptive();
    cfg.switching.gamma = -1.0;
    let (mut s, r) = smc(&cfg, 1e-4);
    assert_eq!(
        (r.status, r.field, r.value),
        (PmsmStatus::NotPositive, PmsmField::SwitchingGamma, -1.0)
    );
    assert_eq!(name(r.field), "switching.gamma");
    let mut out = PmsmOutput::default();
    let (rf, m) = (PmsmReference::default(), PmsmMeasurement::default());
    // SAFETY: valid pointers; the failed init left the storage marked uninitialised.
    let st = unsafe { pmsm_smc_update(s.as_mut_ptr(), &rf, &m, &mut out) };
    assert_eq!(st, PmsmStatus::NotInitialized);
    assert_eq!((out.iq_ref, out.fault), (0.0, PMSM_FAULT_API));

    assert_eq!(smc(&pmsm_smc_config_paper_adaptive(), 0.0).1.field, PmsmField::Ts);
    let mut k = pmsm_smc_config_paper_adaptive();
    k.k = 40.0; // (K̂t/Ĵ)·k·ts = 510·40·1e-4 = 2.04 >= 2
    assert_eq!(smc(&k, 1e-4).1.status, PmsmStatus::Inconsistent);
    let mut kind = pmsm_smc_config_paper_adaptive();
    kind.switching.kind = 99;
    let r = smc(&kind, 1e-4).1;
    assert_eq!(
        (r.status, name(r.field), r.value),
        (PmsmStatus::UnknownKind, "switching.kind", 99.0)
    );
    let mut lim = pmsm_pid_config_paper();
    lim.limit.max = 0.0;
    let mut p = MaybeUninit::<PmsmPid>::uninit();
    // SAFETY: valid pointers.
    let r = unsafe { pmsm_pid_init(p.as_mut_ptr(), &lim, 1e-4) };
    assert_eq!(name(r.field), "limit.max");
    let mut cur = pmsm_current_config_default();
    cur.pole_pairs = 0;
    let mut c = MaybeUninit::<PmsmCurrent>::uninit();
    // SAFETY: valid pointers.
    assert_eq!(name(unsafe { pmsm_current_init(c.as_mut_ptr(), &cur, 1e-4) }.field), "pole_pairs");
}

#[test]
fn null_and_garbage_pointers_give_statuses_not_crashes() {
    let cfg = pmsm_smc_config_paper_adaptive();
    // SAFETY: NULL is allowed by the contract; a zeroed storage is a valid never-initialised one.
    unsafe {
        let r = pmsm_smc_init(ptr::null_mut(), &cfg, 1e-4);
        assert_eq!((r.status, name(r.field)), (PmsmStatus::NullPointer, "storage"));
        let mut s: PmsmSmc = std::mem::zeroed();
        let r = pmsm_smc_init(&mut s, ptr::null(), 1e-4);
        assert_eq!((r.status, name(r.field)), (PmsmStatus::NullPointer, "config"));
        let mut out = PmsmOutput::default();
        let m = PmsmMeasurement::default();
        assert_eq!(pmsm_smc_update(&mut s, ptr::null(), &m, &mut out), PmsmStatus::NullPointer);
        assert_eq!((out.iq_ref, out.fault), (0.0, PMSM_FAULT_API));
        let rf = PmsmReference::default();
        assert_eq!(pmsm_smc_update(&mut s, &rf, &m, ptr::null_mut()), PmsmStatus::NullPointer);
        assert_eq!(pmsm_smc_reset(&mut s), PmsmStatus::NotInitialized);
        assert_eq!(pmsm_supervisor_clear(ptr::null_mut()), PmsmStatus::NullPointer);
        // A storage pointer off by 4 bytes is misaligned for the u64 words.
        let mut words = [0u64; PMSM_SMC_WORDS + 1];
        let odd = words.as_mut_ptr().cast::<u8>().add(4).cast::<PmsmSmc>();
        assert_eq!(pmsm_smc_init(odd, &cfg, 1e-4).status, PmsmStatus::Misaligned);
        assert_eq!(CStr::from_ptr(pmsm_field_name(u16::MAX)).to_str(), Ok("unknown"));
    }
}

#[test]
fn nan_and_absurd_measurements_give_zero_current_and_the_fault_bit_and_the_loop_goes_on() {
    let (mut s, _) = smc(&pmsm_smc_config_paper_adaptive(), 1e-4);
    let rf = PmsmReference { theta: 1.0, omega: 0.0, alpha: 0.0 };
    let mut out = PmsmOutput::default();
    let mut step = |theta: f32| {
        let m = PmsmMeasurement { theta, ..Default::default() };
        // SAFETY: valid pointers; initialised storage.
        assert_eq!(unsafe { pmsm_smc_update(s.as_mut_ptr(), &rf, &m, &mut out) }, PmsmStatus::Ok);
        out
    };
    let nan = step(f32::NAN);
    assert_eq!((nan.iq_ref, nan.fault), (0.0, PMSM_FAULT_NON_FINITE_INPUT));
    let huge = step(1e30);
    assert_eq!((huge.iq_ref, huge.fault), (0.0, PMSM_FAULT_ABSURD_INPUT));
    let ok = step(0.0);
    assert_eq!((ok.fault, ok.e_hat, ok.u_ks), (0, 0.0, 500.0)); // Ê untouched by the faults
}

#[test]
fn the_other_blocks_run_through_the_api() {
    // SAFETY: valid pointers to storages, configs and outputs throughout.
    unsafe {
        let mut e = MaybeUninit::<PmsmEncoder>::uninit();
        assert_eq!(
            pmsm_encoder_init(e.as_mut_ptr(), &pmsm_encoder_config_default()).status,
            PmsmStatus::Ok
        );
        let mut eo = PmsmEncoderOutput::default();
        pmsm_encoder_update(e.as_mut_ptr(), 65535, &mut eo); // first reading −1 on a 16-bit counter
        pmsm_encoder_update(e.as_mut_ptr(), 1, &mut eo); // wraps forward by 2
        assert_eq!(eo.count, 1);
        assert!((eo.theta - std::f32::consts::TAU / 4096.0).abs() < 1e-9);

        let mut v = MaybeUninit::<PmsmVelocity>::uninit();
        let fd = PmsmVelocityConfig {
            kind: PMSM_VELOCITY_FILTERED_DIFFERENCE,
            bandwidth: 0.0,
            tau: 0.0,
        };
        assert_eq!(pmsm_velocity_init(v.as_mut_ptr(), &fd, 1e-3).status, PmsmStatus::Ok);
        let mut ve = PmsmSpeedEstimate::default();
        pmsm_velocity_update(v.as_mut_ptr(), 0.0, &mut ve);
        pmsm_velocity_update(v.as_mut_ptr(), 0.002, &mut ve); // 0.002 rad in 1 ms = 2 rad/s
        assert!((ve.omega - 2.0).abs() < 1e-4, "{}", ve.omega);

        let mut c = MaybeUninit::<PmsmCurrent>::uninit();
        assert_eq!(
            pmsm_current_init(c.as_mut_ptr(), &pmsm_current_config_default(), 1e-4).status,
            PmsmStatus::Ok
        );
        let mut vo = PmsmVoltageOutput::default();
        let z = PmsmDq::default();
        pmsm_current_update(c.as_mut_ptr(), z, PmsmDq { d: f32::NAN, q: 0.0 }, 0.0, &mut vo);
        assert_eq!((vo.u.d, vo.u.q, vo.fault), (0.0, 0.0, PMSM_FAULT_NON_FINITE_INPUT));

        let mut sup = MaybeUninit::<PmsmSupervisor>::uninit();
        assert_eq!(
            pmsm_supervisor_init(sup.as_mut_ptr(), &pmsm_supervisor_config_default(), 1e-4).status,
            PmsmStatus::Ok
        );
        let mut latched = 0u16;
        let rf = PmsmReference { theta: 10.0, omega: 0.0, alpha: 0.0 }; // |e| = 10 > 2π
        pmsm_supervisor_check(sup.as_mut_ptr(), &rf, &PmsmMeasurement::default(), 1, &mut latched);
        assert_eq!(latched, PMSM_FAULT_FOLLOWING_ERROR);
        let mut o = PmsmOutput { iq_ref: 3.0, ..Default::default() };
        pmsm_supervisor_gate(sup.as_mut_ptr(), &mut o);
        assert_eq!((o.iq_ref, o.fault), (0.0, PMSM_FAULT_FOLLOWING_ERROR));

        let mut p = MaybeUninit::<PmsmPid>::uninit();
        assert_eq!(
            pmsm_pid_init(p.as_mut_ptr(), &pmsm_pid_config_paper(), 1e-4).status,
            PmsmStatus::Ok
        );
        let mut o = PmsmOutput::default();
        let one = PmsmReference { theta: 1.0, ..Default::default() };
        // e = 1 rad: P = K_P e = 200 A on the first sample.
        pmsm_pid_update(p.as_mut_ptr(), &one, &PmsmMeasurement::default(), &mut o);
        assert_eq!(o.p, 200.0);
        let mut st = MaybeUninit::<PmsmStw>::uninit();
        assert_eq!(
            pmsm_stw_init(st.as_mut_ptr(), &pmsm_stw_config_paper_comparison(), 1e-4).status,
            PmsmStatus::Ok
        );
        let mut ca = MaybeUninit::<PmsmCascade>::uninit();
        assert_eq!(
            pmsm_cascade_init(ca.as_mut_ptr(), &pmsm_cascade_config_paper(), 1e-4).status,
            PmsmStatus::Ok
        );
        let mut o = PmsmOutput::default();
        // e = 1: ω* = 10 rad/s; i* = K_pω·10 + K_iω·ts·10 = 50 + 0.05 (or 50 before integrating).
        pmsm_cascade_update(
            ca.as_mut_ptr(),
            &PmsmReference { theta: 1.0, ..Default::default() },
            &PmsmMeasurement::default(),
            &mut o,
        );
        assert!((o.iq_ref - 50.0).abs() <= 0.051, "{}", o.iq_ref);
    }
}

#[test]
fn fault_constants_match_the_core() {
    use pmsm_control::Fault;
    assert_eq!(PMSM_FAULT_NON_FINITE_INPUT, Fault::NON_FINITE_INPUT.0);
    assert_eq!(PMSM_FAULT_ABSURD_INPUT, Fault::ABSURD_INPUT.0);
    assert_eq!(PMSM_FAULT_NON_FINITE_STATE, Fault::NON_FINITE_STATE.0);
    assert_eq!(PMSM_FAULT_FOLLOWING_ERROR, Fault::FOLLOWING_ERROR.0);
    assert_eq!(PMSM_FAULT_OVERSPEED, Fault::OVERSPEED.0);
    assert_eq!(PMSM_FAULT_STALE_MEASUREMENT, Fault::STALE_MEASUREMENT.0);
}
