//! The FMU's `modelDescription.xml`: the checked-in copy is what the
//! generator writes (byte for byte), and the XML, read back with an
//! independent reader, obeys the FMI 2.0 rules (encoded here, not taken from
//! the generator).
//!
//! Regenerate the checked-in file after changing the variable table:
//! `LARYNX_BLESS=1 cargo test --test model_description`.

use laryngoscopy::fmi2::model_description::{
    guid, model_description_xml, CAPABILITIES, DEFAULT_EXPERIMENT, GUID,
    GUID_INTERFACE_FINGERPRINT, LOG_CATEGORIES, MODEL_IDENTIFIER, SUPPORTS_MODEL_EXCHANGE, UNITS,
};
use laryngoscopy::fmi2::variables::{
    by_name, by_value_reference, interface_fingerprint, markdown_table, BaseType, Value,
    VariableId, MATERIAL_ITEMS, SCALAR_VARIABLES, VARIABLES,
};
use laryngoscopy::model::{MaterialKind, ModelParameters};
use quick_xml::events::{BytesStart, Event};
use quick_xml::{Reader, XmlVersion};
use std::collections::{BTreeMap, BTreeSet, HashSet};
use std::path::PathBuf;

const BLESS_HINT: &str = "regenerate it with `LARYNX_BLESS=1 cargo test --test model_description` \
     (and change fmi2::model_description::GUID if the variable interface changed)";

fn checked_in_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("modelDescription/modelDescription.xml")
}

// ---------------------------------------------------------------------------
// A small XML tree reader, independent of the generator's serde structs.

#[derive(Debug, Clone)]
struct Element {
    name: String,
    attrs: Vec<(String, String)>,
    children: Vec<Element>,
    text: String,
}

impl Element {
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }

    fn req(&self, name: &str) -> &str {
        self.attr(name)
            .unwrap_or_else(|| panic!("<{}> lacks attribute {name}", self.name))
    }

    fn child(&self, name: &str) -> Option<&Element> {
        let mut it = self.children.iter().filter(|c| c.name == name);
        let first = it.next();
        assert!(it.next().is_none(), "<{}> has several <{name}>", self.name);
        first
    }

    fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Element> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }
}

fn element_of(start: &BytesStart) -> Element {
    let name = start.name().as_ref().to_string();
    let mut attrs = Vec::new();
    for a in start.attributes() {
        let a = a.expect("well-formed attribute");
        let key = a.key.as_ref().to_string();
        let value = a
            .normalized_value(XmlVersion::Explicit1_0)
            .unwrap()
            .into_owned();
        assert!(
            !attrs.iter().any(|(k, _): &(String, String)| *k == key),
            "duplicate attribute {key} on <{name}>"
        );
        attrs.push((key, value));
    }
    Element {
        name,
        attrs,
        children: Vec::new(),
        text: String::new(),
    }
}

fn parse(xml: &str) -> Element {
    let mut reader = Reader::from_str(xml);
    let mut stack: Vec<Element> = Vec::new();
    let mut root = None;
    let mut saw_decl = false;
    loop {
        match reader.read_event().expect("well-formed XML") {
            Event::Decl(d) => {
                assert_eq!(&*d.version().unwrap(), "1.0");
                assert_eq!(&*d.encoding().unwrap().unwrap(), "UTF-8");
                saw_decl = true;
            }
            Event::Start(s) => stack.push(element_of(&s)),
            Event::Empty(s) => {
                let e = element_of(&s);
                stack.last_mut().expect("a single root").children.push(e);
            }
            Event::End(_) => {
                let e = stack.pop().unwrap();
                match stack.last_mut() {
                    Some(parent) => parent.children.push(e),
                    None => root = Some(e),
                }
            }
            Event::Text(t) => {
                let t = t.xml10_content();
                if let Some(top) = stack.last_mut() {
                    top.text.push_str(&t);
                }
            }
            Event::Eof => break,
            other => panic!("unexpected XML event {other:?}"),
        }
    }
    assert!(saw_decl, "no XML declaration");
    assert!(stack.is_empty());
    root.expect("a root element")
}

fn generated() -> Element {
    parse(&model_description_xml(GUID))
}

// ---------------------------------------------------------------------------
// (a) The checked-in file.

#[test]
fn checked_in_model_description_is_up_to_date() {
    let xml = model_description_xml(GUID);
    let path = checked_in_path();
    if std::env::var_os("LARYNX_BLESS").is_some_and(|v| v != "0" && !v.is_empty()) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &xml).unwrap();
        eprintln!("wrote {}", path.display());
        return;
    }
    let on_disk = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}; {BLESS_HINT}", path.display()));
    if on_disk != xml {
        let line = on_disk
            .lines()
            .zip(xml.lines())
            .position(|(a, b)| a != b)
            .map(|i| i + 1)
            .unwrap_or(on_disk.lines().count().min(xml.lines().count()) + 1);
        panic!(
            "{} differs from the generated model description (first at line {line}); {BLESS_HINT}",
            path.display()
        );
    }
}

#[test]
fn guid_changes_with_the_variable_interface() {
    assert_eq!(guid(), GUID);
    let inner = GUID
        .strip_prefix('{')
        .and_then(|g| g.strip_suffix('}'))
        .expect("GUID in braces");
    let groups: Vec<&str> = inner.split('-').collect();
    assert_eq!(
        groups.iter().map(|g| g.len()).collect::<Vec<_>>(),
        [8, 4, 4, 4, 12],
        "GUID is a UUID"
    );
    assert!(inner
        .chars()
        .all(|c| c == '-' || c.is_ascii_digit() || ('a'..='f').contains(&c)));
    assert_eq!(
        interface_fingerprint(),
        GUID_INTERFACE_FINGERPRINT,
        "the variable interface changed: give fmi2::model_description::GUID a new random UUID, \
         set GUID_INTERFACE_FINGERPRINT = {:#x}, and regenerate the XML \
         (LARYNX_BLESS=1 cargo test --test model_description)",
        interface_fingerprint()
    );
}

// ---------------------------------------------------------------------------
// (b) The FMI 2.0 rules.

#[test]
fn root_interfaces_and_experiment() {
    let root = generated();
    assert_eq!(root.name, "fmiModelDescription");
    assert_eq!(root.req("fmiVersion"), "2.0");
    assert_eq!(root.req("modelName"), MODEL_IDENTIFIER);
    assert_eq!(root.req("guid"), GUID);
    assert_eq!(
        root.req("generationTool"),
        format!("laryngoscopy {}", env!("CARGO_PKG_VERSION"))
    );
    assert!(!root.req("description").is_empty());
    for flag in ["needsExecutionTool", "canGetAndSetFMUstate"] {
        assert!(
            root.attr(flag).is_none(),
            "{flag} belongs on the interface elements"
        );
    }

    // Children in the order of the schema's sequence.
    let order = [
        "ModelExchange",
        "CoSimulation",
        "UnitDefinitions",
        "TypeDefinitions",
        "LogCategories",
        "DefaultExperiment",
        "VendorAnnotations",
        "ModelVariables",
        "ModelStructure",
    ];
    let positions: Vec<usize> = root
        .children
        .iter()
        .map(|c| {
            order
                .iter()
                .position(|o| *o == c.name)
                .unwrap_or_else(|| panic!("unexpected <{}>", c.name))
        })
        .collect();
    assert!(
        positions.windows(2).all(|w| w[0] < w[1]),
        "root children out of order or repeated"
    );

    let b = |x: bool| if x { "true" } else { "false" };
    let c = CAPABILITIES;
    let cs = root.child("CoSimulation").expect("CoSimulation");
    // Model Exchange is declared only once it is implemented.
    let me = root.child("ModelExchange");
    assert_eq!(me.is_some(), SUPPORTS_MODEL_EXCHANGE);
    let expect_cs = [
        ("modelIdentifier", MODEL_IDENTIFIER),
        (
            "canHandleVariableCommunicationStepSize",
            b(c.can_handle_variable_communication_step_size),
        ),
        ("canGetAndSetFMUstate", b(c.can_get_and_set_fmu_state)),
        ("canSerializeFMUstate", b(c.can_serialize_fmu_state)),
        (
            "providesDirectionalDerivative",
            b(c.provides_directional_derivative),
        ),
        ("needsExecutionTool", b(c.needs_execution_tool)),
        (
            "canNotUseMemoryManagementFunctions",
            b(c.can_not_use_memory_management_functions),
        ),
        (
            "canBeInstantiatedOnlyOncePerProcess",
            b(c.can_be_instantiated_only_once_per_process),
        ),
    ];
    for (k, v) in expect_cs {
        assert_eq!(cs.req(k), v, "CoSimulation {k}");
        if let Some(me) = me.filter(|_| {
            k != "canHandleVariableCommunicationStepSize" && k != "providesDirectionalDerivative"
        }) {
            assert_eq!(me.req(k), v, "ModelExchange {k}");
        }
    }
    // Model Exchange would need d(derivatives)/d(states): not provided.
    if let Some(me) = me {
        assert_eq!(
            me.req("providesDirectionalDerivative"),
            b(c.me_provides_directional_derivative)
        );
        assert_eq!(me.req("providesDirectionalDerivative"), "false");
        assert_eq!(me.req("modelIdentifier"), MODEL_IDENTIFIER);
    }
    const { assert!(SUPPORTS_MODEL_EXCHANGE, "Model Exchange is implemented") };
    if let Some(me) = me {
        assert!(me.attr("canHandleVariableCommunicationStepSize").is_none());
    }
    // The brief's flags, as required by the C layer's plan.
    assert_eq!(cs.req("canHandleVariableCommunicationStepSize"), "true");
    assert_eq!(cs.req("canGetAndSetFMUstate"), "true");
    assert_eq!(cs.req("canSerializeFMUstate"), "true");
    assert_eq!(cs.req("providesDirectionalDerivative"), "true");
    assert_eq!(cs.req("needsExecutionTool"), "false");
    assert_eq!(cs.req("canNotUseMemoryManagementFunctions"), "true");

    let de = root.child("DefaultExperiment").expect("DefaultExperiment");
    assert_eq!(de.req("startTime").parse::<f64>().unwrap(), 0.0);
    assert_eq!(de.req("stopTime").parse::<f64>().unwrap(), 17.0);
    assert_eq!(de.req("stepSize").parse::<f64>().unwrap(), 1.0);
    assert_eq!(DEFAULT_EXPERIMENT.stop_time, 17.0);

    let cats: Vec<&str> = root
        .child("LogCategories")
        .expect("LogCategories")
        .children_named("Category")
        .map(|c| c.req("name"))
        .collect();
    assert_eq!(
        cats,
        [
            "logStatusError",
            "logStatusWarning",
            "logEvents",
            "logSolver",
            "logAll"
        ]
    );
    assert_eq!(cats.len(), LOG_CATEGORIES.len());
}

#[test]
fn the_strict_rust_fmi_parser_would_accept_it() {
    let xml = model_description_xml(GUID);
    assert!(!xml.contains("canHandleMultipleSetPerTimeInstant"));
    let root = parse(&xml);
    for sv in root
        .child("ModelVariables")
        .unwrap()
        .children_named("ScalarVariable")
    {
        assert_eq!(
            sv.children.len(),
            1,
            "{}: exactly one type element and no <Annotations>",
            sv.req("name")
        );
    }
}

#[test]
fn units_and_display_units() {
    let root = generated();
    // name -> (base-unit exponents, display-unit factors)
    type Exponents = BTreeMap<String, i32>;
    type Displays = BTreeMap<String, f64>;
    let mut units: BTreeMap<String, (Exponents, Displays)> = BTreeMap::new();
    for u in root
        .child("UnitDefinitions")
        .expect("UnitDefinitions")
        .children_named("Unit")
    {
        let base = u.child("BaseUnit").expect("every unit has a BaseUnit");
        let exps: BTreeMap<String, i32> = base
            .attrs
            .iter()
            .map(|(k, v)| (k.clone(), v.parse().unwrap()))
            .collect();
        let displays: BTreeMap<String, f64> = u
            .children_named("DisplayUnit")
            .map(|d| (d.req("name").to_string(), d.req("factor").parse().unwrap()))
            .collect();
        assert!(
            units
                .insert(u.req("name").to_string(), (exps, displays))
                .is_none(),
            "unit {} declared twice",
            u.req("name")
        );
    }
    let exps = |s: &[(&str, i32)]| -> BTreeMap<String, i32> {
        s.iter().map(|(k, v)| (k.to_string(), *v)).collect()
    };
    assert_eq!(units["N"].0, exps(&[("kg", 1), ("m", 1), ("s", -2)]));
    assert_eq!(units["Pa"].0, exps(&[("kg", 1), ("m", -1), ("s", -2)]));
    assert_eq!(units["m"].0, exps(&[("m", 1)]));
    assert_eq!(units["rad"].0, exps(&[("rad", 1)]));
    assert_eq!(units["s"].0, exps(&[("s", 1)]));
    assert_eq!(units["1"].0, exps(&[]));
    assert_eq!(units["m"].1["cm"], 100.0);
    assert_eq!(units["rad"].1["deg"], 180.0 / std::f64::consts::PI);
    // 1 Pa = 1e-5 dyn / 1e-4 cm^2 = 10 dyn/cm^2; the paper's 3e6 dyn/cm^2 is 3e5 Pa.
    assert_eq!(units["Pa"].1["dyn/cm2"], 10.0);
    assert_eq!(units["Pa"].1["kPa"], 0.001);
    assert_eq!(units.len(), UNITS.len());

    for sv in root
        .child("ModelVariables")
        .unwrap()
        .children_named("ScalarVariable")
    {
        let t = &sv.children[0];
        if let Some(u) = t.attr("unit") {
            let (_, displays) = units
                .get(u)
                .unwrap_or_else(|| panic!("{}: unit {u} not declared", sv.req("name")));
            if let Some(d) = t.attr("displayUnit") {
                assert!(
                    displays.contains_key(d),
                    "{}: display unit {d} not declared in unit {u}",
                    sv.req("name")
                );
            }
        } else {
            assert!(
                t.attr("displayUnit").is_none(),
                "{}: a displayUnit needs a unit",
                sv.req("name")
            );
        }
        if t.name != "Real" {
            assert!(t.attr("unit").is_none() && t.attr("displayUnit").is_none());
        }
    }
}

/// The FMI 2.0 table of causality × variability (section 2.2.7): `None` for
/// an illegal combination, otherwise the allowed values of `initial` (an
/// empty list: the attribute is not allowed) and its default.
fn legal_initials(
    causality: &str,
    variability: &str,
) -> Option<(&'static [&'static str], Option<&'static str>)> {
    const EXACT: &[&str] = &["exact"];
    const CALC: &[&str] = &["calculated", "approx"];
    const ANY: &[&str] = &["calculated", "exact", "approx"];
    const NONE: &[&str] = &[];
    match (causality, variability) {
        // (a)
        ("output" | "local", "constant") => Some((EXACT, Some("exact"))),
        // (b)
        ("parameter", "fixed" | "tunable") => Some((EXACT, Some("exact"))),
        // (c), (d)
        ("calculatedParameter" | "local", "fixed" | "tunable") => Some((CALC, Some("calculated"))),
        // (e)
        ("input", "discrete" | "continuous") => Some((NONE, None)),
        // (f), (g)
        ("output" | "local", "discrete" | "continuous") => Some((ANY, Some("calculated"))),
        // (h)
        ("independent", "continuous") => Some((NONE, None)),
        _ => None,
    }
}

struct Sv<'a> {
    index: usize,
    name: &'a str,
    vr: u32,
    causality: &'a str,
    variability: &'a str,
    /// Explicit or defaulted.
    initial: Option<&'a str>,
    ty: &'a Element,
}

fn scalar_variables(root: &Element) -> Vec<Sv<'_>> {
    root.child("ModelVariables")
        .expect("ModelVariables")
        .children_named("ScalarVariable")
        .enumerate()
        .map(|(i, sv)| {
            let causality = sv.attr("causality").unwrap_or("local");
            let variability = sv.attr("variability").unwrap_or("continuous");
            let (allowed, default) = legal_initials(causality, variability).unwrap_or_else(|| {
                panic!(
                    "{}: causality {causality} with variability {variability} is illegal",
                    sv.req("name")
                )
            });
            let initial = match sv.attr("initial") {
                Some(i) => {
                    assert!(
                        allowed.contains(&i),
                        "{}: initial={i} not allowed for {causality}/{variability}",
                        sv.req("name")
                    );
                    Some(i)
                }
                None => default,
            };
            Sv {
                index: i + 1,
                name: sv.req("name"),
                vr: sv.req("valueReference").parse().unwrap(),
                causality,
                variability,
                initial,
                ty: &sv.children[0],
            }
        })
        .collect()
}

#[test]
fn variables_are_legal() {
    let root = generated();
    let svs = scalar_variables(&root);
    assert_eq!(svs.len(), VARIABLES.len());

    let mut names = HashSet::new();
    let mut vrs = HashSet::new();
    let mut last_vr = None;
    for v in &svs {
        assert!(names.insert(v.name), "duplicate name {}", v.name);
        assert!(vrs.insert(v.vr), "duplicate value reference {}", v.vr);
        assert!(
            last_vr < Some(v.vr),
            "ModelVariables not in value-reference order"
        );
        last_vr = Some(v.vr);
        assert!(
            !v.name.is_empty() && !v.name.contains(['\r', '\n', '\t']),
            "{}: illegal flat name",
            v.name
        );

        let ty = v.ty.name.as_str();
        assert!(
            ["Real", "Integer", "Boolean", "String", "Enumeration"].contains(&ty),
            "{}: type element {ty}",
            v.name
        );
        if ty != "Real" {
            assert_ne!(
                v.variability, "continuous",
                "{}: only Real may be continuous",
                v.name
            );
        }

        // Start: required for inputs and initial = exact or approx; not
        // allowed for initial = calculated and independent variables.
        let start_required =
            v.causality == "input" || matches!(v.initial, Some("exact" | "approx"));
        assert_eq!(
            v.ty.attr("start").is_some(),
            start_required,
            "{}: start {} but required = {start_required}",
            v.name,
            v.ty.attr("start").unwrap_or("absent")
        );
        if let Some(s) = v.ty.attr("start") {
            match ty {
                "Real" => assert!(s.parse::<f64>().unwrap().is_finite()),
                "Integer" | "Enumeration" => {
                    s.parse::<i32>().unwrap();
                }
                "Boolean" => assert!(["true", "false"].contains(&s)),
                _ => {}
            }
        }

        // Bounds contain the start.
        if ["Real", "Integer", "Enumeration"].contains(&ty) {
            let num = |k: &str| v.ty.attr(k).map(|x| x.parse::<f64>().unwrap());
            if let (Some(lo), Some(hi)) = (num("min"), num("max")) {
                assert!(lo <= hi, "{}: min > max", v.name);
            }
            if let Some(s) = num("start") {
                assert!(
                    num("min").is_none_or(|lo| lo <= s),
                    "{}: start < min",
                    v.name
                );
                assert!(
                    num("max").is_none_or(|hi| s <= hi),
                    "{}: start > max",
                    v.name
                );
            }
        } else {
            assert!(v.ty.attr("min").is_none() && v.ty.attr("max").is_none());
        }

        // Every variable is in the table under the same name, vr and type.
        let row = by_name(v.name).unwrap_or_else(|| panic!("{} not in VARIABLES", v.name));
        assert_eq!(row.value_reference(), v.vr);
        assert_eq!(row.index(), v.index);
        assert_eq!(row.kind.as_str(), ty);
        assert_eq!(
            by_value_reference(row.base_type(), v.vr).map(|r| r.name),
            Some(v.name)
        );
    }

    // The brief's variables, by causality.
    let of = |c: &str| -> Vec<&str> {
        svs.iter()
            .filter(|v| v.causality == c)
            .map(|v| v.name)
            .collect()
    };
    assert_eq!(of("input"), ["blade_force"]);
    assert_eq!(
        of("output"),
        [
            "view",
            "blade_tip_displacement",
            "tongue_max_displacement",
            "blade_angle",
            "contact_force",
            "max_von_mises",
            "volume_ratio",
            "newton_iterations",
            "converged",
            "view_beyond_cords",
            "view_limited_by_wall",
            "blade_lateral_angle"
        ]
    );
    assert_eq!(of("parameter").len(), 22);
    for v in svs.iter().filter(|v| v.causality == "parameter") {
        assert_eq!(v.variability, "fixed", "{}", v.name);
    }
}

/// `material` is an Integer in [1, 4] (libcosim sets no Enumeration), with
/// no enumeration type left in the description; its range is exactly the
/// material kinds, and its description names every value.
#[test]
fn material_is_an_integer_whose_range_is_the_material_kinds() {
    let root = generated();
    assert!(
        root.child("TypeDefinitions").is_none(),
        "no enumeration type is declared"
    );
    let svs = scalar_variables(&root);
    assert!(svs.iter().all(|v| v.ty.name != "Enumeration"));
    let material = svs.iter().find(|v| v.name == "material").expect("material");
    assert_eq!(material.ty.name, "Integer");
    assert_eq!(material.ty.req("min"), "1");
    assert_eq!(material.ty.req("max"), "4");
    assert_eq!(material.ty.req("start"), "2");
    let kinds = [
        MaterialKind::Linear,
        MaterialKind::MooneyRivlin,
        MaterialKind::Viscoelastic,
        MaterialKind::StVenantKirchhoff,
    ];
    assert_eq!(MATERIAL_ITEMS.len(), kinds.len());
    for (kind, item) in kinds.into_iter().zip(MATERIAL_ITEMS) {
        assert_eq!(kind.code(), item.value);
        assert_eq!(MaterialKind::from_code(item.value).unwrap(), kind);
    }
    for c in [0, 5] {
        assert!(MaterialKind::from_code(c).is_err(), "{c} is not a material");
    }
    let description = ModelParameters::MATERIAL.description;
    for needle in [
        "1 linear",
        "2 Mooney-Rivlin",
        "3 viscoelastic",
        "4 St Venant-Kirchhoff",
    ] {
        assert!(description.contains(needle), "{needle} in {description}");
    }
}

fn unknowns(list: Option<&Element>) -> Vec<&Element> {
    list.map(|l| {
        assert!(
            l.children.iter().all(|c| c.name == "Unknown"),
            "<{}> holds only <Unknown>",
            l.name
        );
        l.children.iter().collect()
    })
    .unwrap_or_default()
}

fn indices(list: &[&Element]) -> Vec<usize> {
    list.iter()
        .map(|u| u.req("index").parse().unwrap())
        .collect()
}

#[test]
fn model_structure_is_exactly_what_fmi2_requires() {
    let root = generated();
    let svs = scalar_variables(&root);
    let ms = root.child("ModelStructure").expect("ModelStructure");
    let order = ["Outputs", "Derivatives", "InitialUnknowns"];
    let pos: Vec<usize> = ms
        .children
        .iter()
        .map(|c| order.iter().position(|o| *o == c.name).expect("known list"))
        .collect();
    assert!(pos.windows(2).all(|w| w[0] < w[1]));

    // Outputs: every output, once, by its 1-based index, in index order.
    let outputs = unknowns(ms.child("Outputs"));
    let expected: Vec<usize> = svs
        .iter()
        .filter(|v| v.causality == "output")
        .map(|v| v.index)
        .collect();
    assert_eq!(indices(&outputs), expected);

    // Their dependencies name knowns of Continuous-Time Mode / communication
    // points (inputs, continuous states, the independent variable); the
    // FE outputs depend on the blade load.
    let states: Vec<usize> = svs
        .iter()
        .filter_map(|v| v.ty.attr("derivative"))
        .map(|d| d.parse().unwrap())
        .collect();
    assert_eq!(states.len(), laryngoscopy::model::exchange::state_count());
    let inputs: Vec<usize> = svs
        .iter()
        .filter(|v| v.causality == "input" || states.contains(&v.index))
        .map(|v| v.index)
        .collect();
    let blade_force = svs.iter().find(|v| v.name == "blade_force").unwrap().index;
    for u in &outputs {
        let deps: Vec<usize> = u
            .req("dependencies")
            .split_whitespace()
            .map(|d| d.parse().unwrap())
            .collect();
        assert!(deps.windows(2).all(|w| w[0] < w[1]), "dependencies sorted");
        assert!(deps.iter().all(|d| inputs.contains(d)));
        assert!(deps.contains(&blade_force));
        // in Model Exchange the outputs depend on every state
        assert!(states.iter().all(|s| deps.contains(s)));
        let kinds: Vec<&str> = u.req("dependenciesKind").split_whitespace().collect();
        assert_eq!(kinds.len(), deps.len());
        assert!(kinds.iter().all(|k| *k == "dependent"));
    }

    // Derivatives: every variable with a derivative attribute, once, in
    // index order; the state it names is a continuous Real with a nominal
    // and initial exact (start 0), the derivative is calculated.
    let derivatives = unknowns(ms.child("Derivatives"));
    let expected: Vec<usize> = svs
        .iter()
        .filter(|v| v.ty.attr("derivative").is_some())
        .map(|v| v.index)
        .collect();
    assert_eq!(indices(&derivatives), expected);
    for d in &derivatives {
        let der = &svs[d.req("index").parse::<usize>().unwrap() - 1];
        let state = &svs[der.ty.req("derivative").parse::<usize>().unwrap() - 1];
        assert_eq!(der.name, format!("der({})", state.name));
        assert_eq!(der.variability, "continuous");
        assert_eq!(der.initial, Some("calculated"));
        assert!(der.ty.attr("start").is_none());
        assert_eq!(state.variability, "continuous");
        assert_eq!(state.initial, Some("exact"));
        assert_eq!(state.ty.req("start"), "0");
        assert!(state.ty.req("nominal").parse::<f64>().unwrap() > 0.0);
        assert_eq!(state.ty.req("unit"), "Pa");
        assert_eq!(der.ty.req("unit"), "Pa/s");
    }

    // InitialUnknowns: outputs with initial approx/calculated, calculated
    // parameters, and states and derivatives with initial approx/calculated
    // (none), without duplicates, in index order.
    let mut required: BTreeSet<usize> = svs
        .iter()
        .filter(|v| {
            (v.causality == "output" && matches!(v.initial, Some("approx" | "calculated")))
                || v.causality == "calculatedParameter"
        })
        .map(|v| v.index)
        .collect();
    for d in &derivatives {
        let di: usize = d.req("index").parse().unwrap();
        let der = &svs[di - 1];
        let state: usize = der.ty.req("derivative").parse().unwrap();
        for i in [state, di] {
            if matches!(svs[i - 1].initial, Some("approx" | "calculated")) {
                required.insert(i);
            }
        }
    }
    let initial = unknowns(ms.child("InitialUnknowns"));
    assert_eq!(
        indices(&initial),
        required.into_iter().collect::<Vec<_>>(),
        "InitialUnknowns"
    );
    for u in &initial {
        // Either "all knowns" (absent) or a sorted list of knowns of
        // Initialization Mode: inputs and variables with initial = exact.
        if let Some(deps) = u.attr("dependencies") {
            for d in deps.split_whitespace() {
                let k = &svs[d.parse::<usize>().unwrap() - 1];
                assert!(k.causality == "input" || k.initial == Some("exact"));
            }
        }
    }
}

// ---------------------------------------------------------------------------
// (c) Starts agree with the model's defaults.

fn real_start(id: VariableId) -> f64 {
    match id.variable().start {
        Some(Value::Real(x)) => x,
        other => panic!("{id:?}: start {other:?}"),
    }
}

fn int_start(id: VariableId) -> i32 {
    match id.variable().start {
        Some(Value::Integer(i)) => i,
        other => panic!("{id:?}: start {other:?}"),
    }
}

#[test]
fn starts_agree_with_model_parameters_default() {
    let p = ModelParameters::default();
    assert_eq!(int_start(VariableId::Material), p.material.code());
    assert_eq!(
        MaterialKind::from_code(int_start(VariableId::Material)).unwrap(),
        MaterialKind::MooneyRivlin
    );
    assert_eq!(real_start(VariableId::Stiffness), p.stiffness_pa);
    assert_eq!(real_start(VariableId::PoissonRatio), p.poisson_ratio);
    assert_eq!(real_start(VariableId::MooneyRivlinC01Ratio), p.c01_ratio);
    assert_eq!(real_start(VariableId::RelaxationTime), p.relaxation_time_s);
    assert_eq!(
        real_start(VariableId::RelaxationLongTermRatio),
        p.long_term_ratio
    );
    assert_eq!(
        real_start(VariableId::ProsthesisThickness),
        p.prosthesis_thickness_m
    );
    assert_eq!(
        int_start(VariableId::MeshRefinement) as usize,
        p.mesh_refinement
    );
    assert_eq!(
        int_start(VariableId::MaxIncrementHalvings) as usize,
        laryngoscopy::engine::solver::SolverSettings::default().max_cuts
    );
    assert_eq!(real_start(VariableId::PeakForce), 35.0);
    assert!(laryngoscopy::model::loading::PAPER_PEAK_FORCES_N.contains(&35.0));
    assert_eq!(real_start(VariableId::BladeForce), 0.0);
    // With the start values a run with no input connected is the paper's
    // easy case: the built-in curve at 35 N (a master driving blade_force
    // sets use_builtin_load_curve = false).
    assert_eq!(
        VariableId::UseBuiltinLoadCurve.variable().start,
        Some(Value::Boolean(true))
    );
    assert_eq!(
        VariableId::PatientFile.variable().start,
        Some(Value::String(""))
    );

    // The starts pass the model's own validation, and so do the bounds the
    // table declares as closed where validate() accepts them.
    p.validate().unwrap();

    // The generated XML carries the same starts.
    let root = generated();
    let svs = scalar_variables(&root);
    for v in &svs {
        let row = by_name(v.name).unwrap();
        if let Some(s) = row.start {
            assert_eq!(v.ty.req("start"), s.to_string(), "{}", v.name);
        }
    }
    assert_eq!(
        svs.iter()
            .find(|v| v.name == "stiffness")
            .unwrap()
            .ty
            .req("start")
            .parse::<f64>()
            .unwrap(),
        3.0e5
    );
}

#[test]
fn lookups_for_the_c_layer() {
    let stiffness = by_value_reference(BaseType::Real, VariableId::Stiffness.value_reference())
        .expect("fmi2SetReal(stiffness)");
    assert_eq!(stiffness.id, VariableId::Stiffness);
    assert!(
        by_value_reference(BaseType::Integer, VariableId::Stiffness.value_reference()).is_none()
    );
    assert!(by_value_reference(BaseType::Real, 9999).is_none());
    assert_eq!(
        by_value_reference(BaseType::Integer, VariableId::Material.value_reference())
            .unwrap()
            .name,
        "material"
    );
    assert_eq!(
        by_value_reference(BaseType::String, VariableId::PatientFile.value_reference())
            .unwrap()
            .name,
        "patient_file"
    );
    assert!(by_name("no_such_variable").is_none());
    let md = markdown_table();
    assert!(md.starts_with("| Name | VR |"));
    // the two generated families are one row each
    assert_eq!(
        md.lines().filter(|l| l.starts_with("| `")).count(),
        SCALAR_VARIABLES.len() + 2 + MATERIAL_ITEMS.len()
    );
    // the families by value reference
    let n = laryngoscopy::model::exchange::state_count() as u32;
    let first = by_value_reference(BaseType::Real, 1000).unwrap();
    assert_eq!(first.name, "q[0].xx");
    let last = by_value_reference(BaseType::Real, 1000 + n - 1).unwrap();
    assert_eq!(by_name(last.name), Some(last));
    let der = by_value_reference(BaseType::Real, 5000 + n - 1).unwrap();
    assert_eq!(der.name, format!("der({})", last.name));
    assert_eq!(der.derivative_of(), Some(last.index()));
    assert!(by_value_reference(BaseType::Real, 1000 + n).is_none());
    assert!(by_value_reference(BaseType::Integer, 1000).is_none());
}

// ---------------------------------------------------------------------------
// (f) One declaration per variable: a row reaches the XML, the struct's
// Default and the range check.

/// The (min, max) a Real row refuses just outside, and whether each bound
/// itself is accepted.
fn real_probe(lo: f64, hi: f64, open: (bool, bool)) -> [(f64, bool); 4] {
    // the neighbouring doubles (f64::next_up/next_down need Rust 1.86)
    let step = |x: f64, up: bool| {
        if x == 0.0 {
            let tiny = f64::from_bits(1);
            return if up { tiny } else { -tiny };
        }
        let b = x.to_bits();
        f64::from_bits(if (x > 0.0) == up { b + 1 } else { b - 1 })
    };
    [
        (lo, !open.0),
        (step(lo, false), false),
        (hi, !open.1),
        (step(hi, true), false),
    ]
}

#[test]
fn each_declaration_reaches_xml_default_and_validation() {
    use laryngoscopy::fmi2::settings::{FmuSettings, BLADE_FORCE};
    use laryngoscopy::fmi2::variables::declarations;
    use laryngoscopy::model::{Declaration, Range, Scalar};

    let root = generated();
    let svs = scalar_variables(&root);
    let model_default = ModelParameters::default();
    let settings_default = FmuSettings::default();
    let mut seen = 0;
    for d in declarations() {
        seen += 1;
        // honest ranges: FMI bounds are inclusive, so every bound checked
        // is closed and every finite bound is declared in the XML
        if let Range::Real {
            min,
            max,
            open,
            declare_max,
        } = d.range
        {
            assert_eq!(open, (false, false), "{}: an open bound", d.name);
            assert!(
                declare_max || !max.is_finite(),
                "{}: max {max} checked but not declared",
                d.name
            );
            assert!(min <= max, "{}", d.name);
        }
        // the XML: name, value reference, start, min, max, unit,
        // display unit and description are the row's
        let sv = svs
            .iter()
            .find(|s| s.name == d.name)
            .unwrap_or_else(|| panic!("{} is in the XML", d.name));
        assert_eq!(sv.vr, d.value_reference, "{}", d.name);
        let xml_sv = root
            .child("ModelVariables")
            .unwrap()
            .children_named("ScalarVariable")
            .nth(sv.index - 1)
            .unwrap();
        assert_eq!(xml_sv.req("description"), d.description, "{}", d.name);
        assert_eq!(
            sv.ty.attr("start"),
            Some(d.start.to_string().as_str()),
            "{}",
            d.name
        );
        let opt = |v: Option<laryngoscopy::model::Value>| v.map(|x| x.to_string());
        assert_eq!(
            sv.ty.attr("min").map(str::to_string),
            opt(d.xml_min()),
            "{} min",
            d.name
        );
        assert_eq!(
            sv.ty.attr("max").map(str::to_string),
            opt(d.xml_max()),
            "{} max",
            d.name
        );
        assert_eq!(sv.ty.attr("unit"), d.unit, "{} unit", d.name);
        assert_eq!(
            sv.ty.attr("displayUnit"),
            d.display_unit,
            "{} displayUnit",
            d.name
        );
        // the Default of the declared struct is the start value
        let start = Scalar::from(d.start);
        let default = model_default
            .get(d.name)
            .or_else(|| settings_default.get(d.name));
        if d.name != BLADE_FORCE.name {
            assert_eq!(default.as_ref(), Some(&start), "{} default", d.name);
        }
        d.check(&start)
            .unwrap_or_else(|e| panic!("{}: start refused: {e}", d.name));
        // the check accepts the closed bounds and refuses just outside,
        // naming the variable; the struct's validate agrees
        let probes: Vec<(Scalar, bool)> = match d.range {
            Range::Real { min, max, open, .. } => real_probe(min, max, open)
                .into_iter()
                .map(|(x, ok)| (Scalar::Real(x), ok))
                .chain([(Scalar::Real(f64::NAN), false)])
                .collect(),
            Range::Integer { min, max } => vec![
                (Scalar::Integer(min), true),
                (Scalar::Integer(min - 1), false),
                (Scalar::Integer(max), true),
                (Scalar::Integer(max + 1), false),
            ],
            Range::Enumeration { .. } => vec![
                (Scalar::Integer(1), true),
                (Scalar::Integer(4), true),
                (Scalar::Integer(0), false),
                (Scalar::Integer(5), false),
            ],
            Range::Any => vec![],
        };
        for (value, ok) in probes {
            let direct = d.check(&value);
            assert_eq!(direct.is_ok(), ok, "{}: {value:?}", d.name);
            if let Err(e) = &direct {
                let msg = e.to_string();
                assert!(msg.contains(d.name), "{msg} names {}", d.name);
                match d.range {
                    Range::Real { min, max, .. } => assert!(
                        msg.contains(&format!("{min}, {max}")),
                        "{msg} gives the range"
                    ),
                    Range::Integer { min, max } => assert!(
                        msg.contains(&format!("[{min}, {max}]")),
                        "{msg} gives the range"
                    ),
                    _ => {}
                }
            }
            if d.name == BLADE_FORCE.name {
                continue;
            }
            let mut p = model_default.clone();
            let mut s = settings_default.clone();
            let via_struct = match p.set(d.name, &value) {
                Ok(true) => p.validate(),
                Ok(false) => s.set(d.name, &value).map(|found| assert!(found)),
                Err(e) => Err(e),
            };
            assert_eq!(
                via_struct.is_ok(),
                ok,
                "{} via the struct: {value:?}",
                d.name
            );
        }
    }
    assert_eq!(
        seen,
        1 + ModelParameters::DECLARATIONS.len() + FmuSettings::DECLARATIONS.len()
    );
    assert_eq!(seen, 23, "the input and the 22 parameters");
    let _: &Declaration = &ModelParameters::STIFFNESS;
}

#[test]
fn descriptions_are_single_spaced_lines() {
    let root = generated();
    let mut descriptions = vec![root.req("description").to_string()];
    let mut walk = vec![&root];
    while let Some(e) = walk.pop() {
        if let Some(d) = e.attr("description") {
            descriptions.push(d.to_string());
        }
        walk.extend(e.children.iter());
    }
    assert!(descriptions.len() > SCALAR_VARIABLES.len());
    for d in descriptions {
        assert!(
            !d.contains("  ") && !d.contains('\n') && !d.contains('\t'),
            "a description with a run of spaces or a line break: {d:?}"
        );
    }
}

#[test]
fn outputs_are_listed_once() {
    use laryngoscopy::model::Outputs;
    // the CSV columns of `larynx simulate` (scripts depend on them)
    let columns: Vec<&str> = Outputs::COLUMNS.iter().map(|c| c.csv).collect();
    assert_eq!(
        columns.join(","),
        "time_s,blade_force_n,view_m,view_beyond_cords,blade_angle_rad,\
         blade_tip_displacement_m,tongue_max_displacement_m,contact_force_n,\
         max_von_mises_pa,volume_ratio,max_penetration_m,newton_iterations,converged,\
         view_limited_by_wall,blade_lateral_angle_rad"
    );
    // every FMU output is a column, and the getter reads that field
    let outputs: Vec<_> = VARIABLES
        .iter()
        .filter(|v| v.causality == laryngoscopy::fmi2::variables::Causality::Output)
        .collect();
    assert_eq!(outputs.len(), Outputs::FMU_OUTPUTS.len());
    let o = Outputs {
        view_m: 1.0,
        blade_tip_displacement_m: 2.0,
        tongue_max_displacement_m: 3.0,
        blade_angle_rad: 4.0,
        contact_force_n: 5.0,
        max_von_mises_pa: 6.0,
        volume_ratio: 7.0,
        newton_iterations: 8,
        converged: true,
        view_beyond_cords: true,
        blade_lateral_angle_rad: 9.0,
        ..Outputs::default()
    };
    for v in outputs {
        let col = Outputs::COLUMNS
            .iter()
            .find(|c| c.fmu == Some(v.name))
            .unwrap_or_else(|| panic!("{} is a column", v.name));
        let value = o.by_value_reference(v.value_reference()).unwrap();
        let expected = match col.csv {
            "view_m" => Scalar::Real(1.0),
            "blade_tip_displacement_m" => Scalar::Real(2.0),
            "tongue_max_displacement_m" => Scalar::Real(3.0),
            "blade_angle_rad" => Scalar::Real(4.0),
            "contact_force_n" => Scalar::Real(5.0),
            "max_von_mises_pa" => Scalar::Real(6.0),
            "volume_ratio" => Scalar::Real(7.0),
            "newton_iterations" => Scalar::Integer(8),
            "converged" | "view_beyond_cords" => Scalar::Boolean(true),
            "view_limited_by_wall" => Scalar::Boolean(false),
            "blade_lateral_angle_rad" => Scalar::Real(9.0),
            other => panic!("{other} is not an FMU output"),
        };
        assert_eq!(value, expected, "{}", v.name);
        assert_eq!(col.unit, v.unit.or(col.unit), "{}", v.name);
    }
    use laryngoscopy::model::Scalar;
}

// ---------------------------------------------------------------------------
// (c) The second unit, HandForceController: its checked-in
// modelDescription/HandForceController.xml (the same LARYNX_BLESS mechanism),
// its GUID, its declarations and its ModelStructure.

mod hand_force_controller {
    use super::{parse, real_probe, scalar_variables, BLESS_HINT};
    use laryngoscopy::fmi2::hand_force_controller::model_description::{
        model_description_xml, DEFAULT_EXPERIMENT, GUID, GUID_INTERFACE_FINGERPRINT,
        MODEL_IDENTIFIER,
    };
    use laryngoscopy::fmi2::hand_force_controller::variables::{
        declarations, interface_fingerprint, ControllerSettings, VIEW,
    };
    use laryngoscopy::model::{Range, Scalar};
    use std::path::PathBuf;

    fn checked_in_path() -> PathBuf {
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("modelDescription/HandForceController.xml")
    }

    #[test]
    fn checked_in_model_description_is_up_to_date() {
        let xml = model_description_xml(GUID);
        let path = checked_in_path();
        if std::env::var_os("LARYNX_BLESS").is_some_and(|v| v != "0" && !v.is_empty()) {
            std::fs::write(&path, &xml).unwrap();
            eprintln!("wrote {}", path.display());
            return;
        }
        let on_disk = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}; {BLESS_HINT}", path.display()));
        assert!(
            on_disk == xml,
            "{} differs from the generated model description; {BLESS_HINT}",
            path.display()
        );
    }

    #[test]
    fn guid_changes_with_the_variable_interface() {
        assert_ne!(GUID, laryngoscopy::fmi2::model_description::GUID);
        assert_eq!(
            interface_fingerprint(),
            GUID_INTERFACE_FINGERPRINT,
            "the controller's variable interface changed: give \
             fmi2::hand_force_controller::model_description::GUID a new random UUID, set \
             GUID_INTERFACE_FINGERPRINT = {:#x}, and regenerate the XML",
            interface_fingerprint()
        );
    }

    #[test]
    fn co_simulation_only_with_the_default_experiment() {
        let root = parse(&model_description_xml(GUID));
        assert_eq!(root.req("modelName"), MODEL_IDENTIFIER);
        assert_eq!(root.req("guid"), GUID);
        assert!(root.child("ModelExchange").is_none());
        let cs = root.child("CoSimulation").expect("CoSimulation");
        assert_eq!(cs.req("modelIdentifier"), "HandForceController");
        assert_eq!(cs.req("canGetAndSetFMUstate"), "true");
        assert_eq!(cs.req("canSerializeFMUstate"), "true");
        assert_eq!(cs.req("canHandleVariableCommunicationStepSize"), "true");
        let de = root.child("DefaultExperiment").unwrap();
        assert_eq!(de.req("startTime"), "0");
        assert_eq!(de.req("stopTime"), "20");
        assert_eq!(de.req("stepSize"), "0.1");
        assert_eq!(DEFAULT_EXPERIMENT.stop_time, 20.0);
    }

    #[test]
    fn names_value_references_and_structure() {
        let root = parse(&model_description_xml(GUID));
        let svs = scalar_variables(&root);
        let got: Vec<(&str, u32, &str, &str)> = svs
            .iter()
            .map(|s| (s.name, s.vr, s.causality, s.variability))
            .collect();
        assert_eq!(
            got,
            [
                ("view", 1, "input", "continuous"),
                ("blade_force", 100, "output", "continuous"),
                ("force_demand", 101, "output", "continuous"),
                ("view_error", 102, "output", "continuous"),
                ("at_force_limit", 103, "output", "discrete"),
                ("target_view", 200, "parameter", "tunable"),
                ("proportional_gain", 201, "parameter", "tunable"),
                ("integral_gain", 202, "parameter", "tunable"),
                ("force_limit", 203, "parameter", "fixed"),
                ("force_rate_limit", 204, "parameter", "fixed"),
                ("neuromuscular_time_constant", 205, "parameter", "fixed"),
                ("initial_force", 206, "parameter", "fixed"),
            ]
        );
        assert_eq!(svs[4].ty.name, "Boolean");
        assert_eq!(svs[0].ty.attr("displayUnit"), Some("cm"));
        assert!(svs[0].ty.attr("min").is_none() && svs[0].ty.attr("max").is_none());
        let ms = root.child("ModelStructure").unwrap();
        let outputs: Vec<(&str, Option<&str>)> = ms
            .child("Outputs")
            .unwrap()
            .children_named("Unknown")
            .map(|u| (u.req("index"), u.attr("dependencies")))
            .collect();
        // blade_force is the lag's state: no direct feedthrough from view
        assert_eq!(
            outputs,
            [
                ("2", Some("")),
                ("3", Some("1")),
                ("4", Some("1")),
                ("5", Some("1"))
            ]
        );
        let initial: Vec<&str> = ms
            .child("InitialUnknowns")
            .unwrap()
            .children_named("Unknown")
            .map(|u| u.req("index"))
            .collect();
        assert_eq!(initial, ["2", "3", "4", "5"]);
    }

    /// Every declaration reaches the XML; its start is the struct's
    /// default; the check accepts exactly the declared range (the bounds
    /// included unless open) and refuses just outside, naming the variable.
    #[test]
    fn each_declaration_reaches_xml_default_and_validation() {
        let root = parse(&model_description_xml(GUID));
        let svs = scalar_variables(&root);
        let defaults = ControllerSettings::default();
        let mut seen = 0;
        for d in declarations() {
            seen += 1;
            let sv = svs.iter().find(|s| s.name == d.name).unwrap();
            assert_eq!(sv.vr, d.value_reference);
            assert_eq!(sv.ty.attr("start"), Some(d.start.to_string().as_str()));
            let opt = |v: Option<laryngoscopy::model::Value>| v.map(|x| x.to_string());
            assert_eq!(sv.ty.attr("min").map(str::to_string), opt(d.xml_min()));
            assert_eq!(sv.ty.attr("max").map(str::to_string), opt(d.xml_max()));
            assert_eq!(sv.ty.attr("unit"), d.unit, "{}", d.name);
            let start = Scalar::from(d.start);
            if d.name != VIEW.name {
                assert_eq!(defaults.get(d.name), Some(start.clone()), "{}", d.name);
            }
            d.check(&start).unwrap();
            let Range::Real { min, max, open, .. } = d.range else {
                panic!("{}: every variable is Real", d.name)
            };
            // honest ranges: closed bounds only (FMI bounds are inclusive)
            assert_eq!(open, (false, false), "{}: an open bound", d.name);
            let mut probes: Vec<(f64, bool)> = vec![(f64::NAN, false), (f64::INFINITY, false)];
            if min.is_finite() {
                probes.extend(real_probe(min, max, open));
                // inside the declared range: accepted
                probes.push((0.5 * (min + max), true));
            } else {
                probes.extend([(-1e300, true), (1e300, true), (0.0, true)]);
            }
            for (x, ok) in probes {
                let r = d.check(&Scalar::Real(x));
                assert_eq!(r.is_ok(), ok, "{} = {x}", d.name);
                if let Err(e) = r {
                    assert!(e.to_string().contains(d.name), "{e}");
                }
                if d.name != VIEW.name {
                    let mut s = defaults.clone();
                    assert_eq!(
                        s.set(d.name, &Scalar::Real(x)).is_ok(),
                        ok,
                        "{} = {x}",
                        d.name
                    );
                }
            }
        }
        assert_eq!(seen, 8, "the input and the seven parameters");
    }
}
