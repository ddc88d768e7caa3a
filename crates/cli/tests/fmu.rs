//! `pmsm fmu`: the archive's entries (read back with an independent zip reader: the
//! central directory, then each local entry inflated and checked against its CRC-32), and
//! its input errors (exit 2, nothing written).

use std::io::Read as _;
use std::path::Path;

use assert_cmd::Command;
use predicates::prelude::*;

fn pmsm() -> Command {
    Command::cargo_bin("pmsm").unwrap()
}

fn u16_at(b: &[u8], i: usize) -> usize {
    u16::from_le_bytes([b[i], b[i + 1]]) as usize
}

fn u32_at(b: &[u8], i: usize) -> usize {
    u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]) as usize
}

/// (name, contents) of every entry, per APPNOTE 4.3: end record → central directory →
/// local headers.
fn unzip(b: &[u8]) -> Vec<(String, Vec<u8>)> {
    let end = b.len() - 22;
    assert_eq!(u32_at(b, end), 0x0605_4b50, "end of central directory record");
    let (n, mut at) = (u16_at(b, end + 10), u32_at(b, end + 16));
    let mut out = Vec::new();
    for _ in 0..n {
        assert_eq!(u32_at(b, at), 0x0201_4b50);
        let (method, crc, csize, size) =
            (u16_at(b, at + 10), u32_at(b, at + 16), u32_at(b, at + 20), u32_at(b, at + 24));
        let (name_len, extra, comment) =
            (u16_at(b, at + 28), u16_at(b, at + 30), u16_at(b, at + 32));
        let name = String::from_utf8(b[at + 46..at + 46 + name_len].to_vec()).unwrap();
        let local = u32_at(b, at + 42);
        assert_eq!(u32_at(b, local), 0x0403_4b50);
        let data = local + 30 + u16_at(b, local + 26) + u16_at(b, local + 28);
        assert_eq!(method, 8, "deflate");
        let mut raw = Vec::new();
        flate2::read::DeflateDecoder::new(&b[data..data + csize]).read_to_end(&mut raw).unwrap();
        assert_eq!(raw.len(), size);
        assert_eq!(crc32fast::hash(&raw) as usize, crc, "{name}");
        out.push((name, raw));
        at += 46 + name_len + extra + comment;
    }
    out
}

#[test]
fn the_archive_holds_the_model_description_the_binary_and_the_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("c.fmu");
    pmsm()
        .env("PMSM_FMU_DLL", "") // without the win64 DLL, whatever this machine has built
        .args(["fmu", "fig3", "--controller", "adaptive", "--part", "controller", "--out"])
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("wrote"))
        .stdout(predicate::str::contains("binaries linux64 only: no win64 DLL"));
    let entries = unzip(&std::fs::read(&out).unwrap());
    let names: Vec<_> = entries.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "modelDescription.xml",
            "binaries/linux64/pmsm_fig3_adaptive_controller.so",
            "resources/pmsm.toml"
        ]
    );
    let xml = String::from_utf8(entries[0].1.clone()).unwrap();
    let resource = String::from_utf8(entries[2].1.clone()).unwrap();
    assert!(xml.contains(r#"fmiVersion="2.0""#));
    assert!(xml.contains(r#"modelIdentifier="pmsm_fig3_adaptive_controller""#));
    assert!(
        xml.contains(r#"<DefaultExperiment startTime="0" stopTime="4.0" stepSize="0.0001"/>"#),
        "{xml}"
    );
    // One GUID in both files.
    let guid = resource.lines().find_map(|l| l.strip_prefix("guid = ")).unwrap().trim_matches('"');
    assert!(xml.contains(&format!(r#"guid="{guid}""#)));
    // The binary is an ELF shared object exporting the FMI entry points.
    let so = &entries[1].1;
    assert_eq!(&so[..4], b"\x7fELF");
    for f in ["fmi2Instantiate", "fmi2DoStep", "fmi2SerializeFMUstate", "fmi2GetBooleanStatus"] {
        assert!(so.windows(f.len()).any(|w| w == f.as_bytes()), "{f}");
    }
    // The same inputs give the same archive (fixed dates, deterministic deflate).
    let again = dir.path().join("d.fmu");
    pmsm()
        .env("PMSM_FMU_DLL", "")
        .args(["fmu", "fig3", "--controller", "adaptive", "--part", "controller", "--out"])
        .arg(&again)
        .assert()
        .success();
    assert_eq!(std::fs::read(&out).unwrap(), std::fs::read(&again).unwrap());
}

#[test]
fn a_win64_dll_goes_in_beside_the_linux_binary_and_a_missing_one_is_an_error() {
    // The DLL's bytes are copied as they are (the real one is built and its exports checked
    // by .ci/fmu.sh with x86_64-w64-mingw32-objdump; it cannot run here).
    let dir = tempfile::tempdir().unwrap();
    let dll = dir.path().join("pmsm_fmu.dll");
    std::fs::write(&dll, b"MZ not really a DLL").unwrap();
    let out = dir.path().join("w.fmu");
    pmsm()
        .env("PMSM_FMU_DLL", &dll)
        .args(["fmu", "fig3", "--controller", "adaptive", "--part", "closed-loop", "--out"])
        .arg(&out)
        .assert()
        .success()
        .stdout(predicate::str::contains("binaries linux64 and win64"));
    let entries = unzip(&std::fs::read(&out).unwrap());
    let names: Vec<_> = entries.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "modelDescription.xml",
            "binaries/linux64/pmsm_fig3_adaptive_closed_loop.so",
            "binaries/win64/pmsm_fig3_adaptive_closed_loop.dll",
            "resources/pmsm.toml"
        ]
    );
    assert_eq!(entries[2].1, b"MZ not really a DLL");
    // Named but absent: a failure naming it, and nothing written.
    let missing = dir.path().join("m.fmu");
    pmsm()
        .env("PMSM_FMU_DLL", dir.path().join("nope.dll"))
        .args(["fmu", "fig3", "--controller", "adaptive", "--part", "controller", "--out"])
        .arg(&missing)
        .assert()
        .code(1)
        .stderr(predicate::str::contains("PMSM_FMU_DLL").and(predicate::str::contains("nope.dll")));
    assert!(!missing.exists());
}

#[test]
fn input_errors_exit_2_naming_the_problem_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.fmu");
    let cases: [(&[&str], &str); 4] = [
        (
            &["fmu", "fig3", "--controller", "nope", "--part", "controller"],
            "no controller named \"nope\"",
        ),
        (&["fmu", "fig3", "--controller", "adaptive", "--part", "plant"], "--part"),
        (&["fmu", "nosuch", "--controller", "adaptive", "--part", "controller"], "nosuch"),
        (
            &[
                "fmu",
                "fig3",
                "--controller",
                "adaptive",
                "--part",
                "controller",
                "--set",
                "timing.ts=-1",
            ],
            "timing.ts",
        ),
    ];
    for (args, words) in cases {
        pmsm()
            .current_dir(dir.path())
            .args(args)
            .arg("--out")
            .arg(&out)
            .assert()
            .code(2)
            .stderr(predicate::str::contains(words));
        assert!(!Path::new(&out).exists());
    }
}
