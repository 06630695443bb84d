//! The message set's layout history holds its versioning rule (docs/board-contract.md,
//! "Versions"): `dbc/history/` keeps every released layout of regen.dbc, the current file's layout
//! equals its version's entry there (so a layout change without a version bump fails here), and
//! each minor bump only adds what older readers ignore (`dbc::model::layout_changes`).

use std::path::PathBuf;

use dbc::model::{Database, layout_changes};

fn history() -> Vec<((u8, u8), Database)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("history");
    let mut out: Vec<((u8, u8), Database)> = std::fs::read_dir(&dir)
        .expect("dbc/history exists")
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "dbc"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).expect("readable");
            let db = Database::parse(&text, &p.display().to_string()).expect("a released layout parses");
            let v = dbc::spec::parse_version(&db.version).expect("a released layout has MAJOR.MINOR");
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or_default().to_string();
            assert_eq!(name, format!("regen-{}.{}.dbc", v.0, v.1), "a history file is named for its VERSION");
            (v, db)
        })
        .collect();
    out.sort_by_key(|(v, _)| *v);
    out
}

/// Minor bumps released against the rule, withdrawn for it (dbc/history/README.md), with what the
/// check finds in them: the check must find exactly this.
const WITHDRAWN: &[((u8, u8), &[&str])] = &[(
    (1, 1),
    &[
        "PlantStatus.PlantMode: layout 12|2@1+ (1,0) became 12|1@1+ (1,0)",
        "PlantStatus.PlantSafeState: a new signal in bits an older reader decodes (bits 13)",
        "EcuStatus.Strategy: range [0, 3] became [0, 4]",
        "EcuStatus.Strategy: value table",
    ],
)];

#[test]
fn every_minor_bump_only_adds_what_older_readers_ignore() {
    let h = history();
    assert!(h.len() >= 3, "1.0, 1.1 and 2.0 at least");
    for pair in h.windows(2) {
        let ((old_v, old), (new_v, new)) = (&pair[0], &pair[1]);
        if old_v.0 != new_v.0 {
            continue; // a major bump may change anything
        }
        let changes = layout_changes(old, new);
        match WITHDRAWN.iter().find(|(v, _)| v == new_v) {
            Some((_, expected)) => {
                assert_eq!(changes.len(), expected.len(), "{new_v:?}: {changes:#?}");
                for (got, want) in changes.iter().zip(expected.iter()) {
                    assert!(got.starts_with(want), "{new_v:?}: {got:?} is not {want:?}");
                }
            }
            None => assert!(changes.is_empty(), "{old_v:?} -> {new_v:?} needs a major bump: {changes:#?}"),
        }
    }
}

#[test]
fn the_current_layout_is_its_versions_released_layout() {
    let current = Database::parse(dbc::runtime::REGEN_DBC, "dbc/regen.dbc").expect("parses");
    let v = dbc::spec::parse_version(&current.version).expect("MAJOR.MINOR");
    let h = history();
    let (_, released) = h
        .iter()
        .find(|(hv, _)| *hv == v)
        .unwrap_or_else(|| panic!("dbc/history/regen-{}.{}.dbc is missing: add the release of this version", v.0, v.1));
    assert_eq!(
        layout_changes(released, &current),
        Vec::<String>::new(),
        "regen.dbc changed its layout without a version bump"
    );
    assert!(layout_changes(&current, released).is_empty(), "regen.dbc added to its layout without a version bump");
    assert_eq!(h.last().map(|(hv, _)| *hv), Some(v), "the current version is the newest release");
}

#[test]
fn the_check_finds_a_moved_signal_and_a_new_signal_over_old_bits() {
    // The mutation the rule exists for, on today's layout: PlantSafeState moved into RunState's
    // bits, and a minor bump that adds a signal over FaultBits.
    let text = dbc::runtime::REGEN_DBC;
    let old = Database::parse(text, "old").expect("parses");
    let moved = text.replace(" SG_ PlantSafeState : 13|1@1+", " SG_ PlantSafeState : 14|1@1+");
    let moved = Database::parse(&moved, "moved").expect("parses");
    let c = layout_changes(&old, &moved);
    assert!(c.iter().any(|c| c.starts_with("PlantStatus.PlantSafeState: layout 13|1")), "{c:#?}");
    let added = text.replace(
        " SG_ MsgSetMajor : 56|8@1+ (1,0) [0|255] \"-\" PLANT\n",
        " SG_ MsgSetMajor : 56|8@1+ (1,0) [0|255] \"-\" PLANT\n SG_ Extra : 20|2@1+ (1,0) [0|3] \"-\" PLANT\n",
    );
    let added = Database::parse(&added, "added").expect("parses");
    let c = layout_changes(&old, &added);
    assert_eq!(c.len(), 1, "{c:#?}");
    assert!(c[0].contains("EcuStatus.Extra: a new signal in bits an older reader decodes (bits 20, 21)"), "{c:#?}");
    // A signal in free bits is a minor change.
    let free = text.replace(
        " SG_ CanBusState : 27|2@1+ (1,0) [0|3] \"-\" PLANT\n",
        " SG_ CanBusState : 27|2@1+ (1,0) [0|3] \"-\" PLANT\n SG_ Spare : 29|2@1+ (1,0) [0|3] \"-\" PLANT\n",
    );
    assert!(layout_changes(&old, &Database::parse(&free, "free").expect("parses")).is_empty());
}
