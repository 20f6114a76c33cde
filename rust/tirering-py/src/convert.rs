//! Conversion helpers shared by the binding files: dense matrices, and the keyword options
//! (`**options`) every solver call takes, read into the core's option structs so
//! that their defaults are written once, in the core (`ContactOptions::default()`,
//! `RollingOptions::default()`), and exported as `CONTACT_DEFAULTS` /
//! `ROLLING_DEFAULTS`. No physics here.

use nalgebra::Matrix3;
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use tirering_core::contact::{ContactOptions, Method};
use tirering_core::machine::Direction;
use tirering_core::rolling::{RollingOptions, Start};

/// A row-major `rows.len() x ncols` numpy matrix.
pub fn matrix<'py>(
    py: Python<'py>,
    rows: &[Vec<f64>],
    ncols: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape([rows.len(), ncols])
}

/// A 3x3 nalgebra matrix as a numpy matrix.
pub fn matrix3<'py>(py: Python<'py>, m: &Matrix3<f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let rows: Vec<Vec<f64>> = (0..3)
        .map(|i| (0..3).map(|j| m[(i, j)]).collect())
        .collect();
    matrix(py, &rows, 3)
}

/// One keyword option of a binding call: its value as Python sees it (for the exported
/// defaults) and how a Python value is read into it (for the call).
trait Field {
    /// The current value as a Python object.
    fn get<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>>;
    /// Read `value` (never None: None keeps the default) into the field `name`.
    fn set(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()>;
}

/// A wrong Python type for the option `name` as a ParameterError.
fn wrong_type(name: &str, value: &Bound<'_, PyAny>, allowed: &str) -> PyErr {
    let shown = value
        .repr()
        .map_or_else(|_| "?".to_string(), |r| r.to_string());
    crate::error::to_pyerr(tirering_core::Error::choice(name, shown, allowed))
}

impl Field for f64 {
    fn get<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(self.into_pyobject(py)?.into_any())
    }
    fn set(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        *self = value
            .extract()
            .map_err(|_| wrong_type(name, value, "a number"))?;
        Ok(())
    }
}

impl Field for Option<f64> {
    fn get<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(self.into_pyobject(py)?.into_any())
    }
    fn set(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        *self = Some(
            value
                .extract()
                .map_err(|_| wrong_type(name, value, "a number or None"))?,
        );
        Ok(())
    }
}

impl Field for usize {
    fn get<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(self.into_pyobject(py)?.into_any())
    }
    fn set(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        *self = value
            .extract()
            .map_err(|_| wrong_type(name, value, "a non-negative integer"))?;
        Ok(())
    }
}

impl Field for bool {
    fn get<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(self.into_pyobject(py)?.to_owned().into_any())
    }
    fn set(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        *self = value
            .extract()
            .map_err(|_| wrong_type(name, value, "True or False"))?;
        Ok(())
    }
}

impl Field for Direction {
    fn get<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(self.name().into_pyobject(py)?.into_any())
    }
    fn set(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let allowed = "'forward' or 'reverse'";
        let s: String = value
            .extract()
            .map_err(|_| wrong_type(name, value, allowed))?;
        // the core's parse error carries no value; name the string given
        *self = Direction::parse(&s).map_err(|_| {
            crate::error::to_pyerr(tirering_core::Error::choice(name, s.as_str(), allowed))
        })?;
        Ok(())
    }
}

/// The contact methods by their Python names, the default first.
const METHODS: [(&str, Method); 2] = [
    ("newton", Method::Newton),
    ("substitution", Method::Substitution),
];

impl Field for Method {
    fn get<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let name = METHODS.iter().find(|(_, m)| m == self).map_or("?", |m| m.0);
        Ok(name.into_pyobject(py)?.into_any())
    }
    fn set(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let allowed = "'newton' or 'substitution'";
        let s: String = value
            .extract()
            .map_err(|_| wrong_type(name, value, allowed))?;
        *self = METHODS
            .iter()
            .find(|(n, _)| *n == s)
            .map(|m| m.1)
            .ok_or_else(|| {
                crate::error::to_pyerr(tirering_core::Error::choice(name, s.as_str(), allowed))
            })?;
        Ok(())
    }
}

/// `periodic_start`: True starts the belt on its periodic motion, False at rest.
impl Field for Start {
    fn get<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        (*self == Start::Periodic).get(py)
    }
    fn set(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut periodic = true;
        periodic.set(name, value)?;
        *self = if periodic {
            Start::Periodic
        } else {
            Start::Static
        };
        Ok(())
    }
}

/// Named fields of an options struct.
type Fields<'a, const N: usize> = [(&'static str, &'a mut dyn Field); N];

/// The keyword names of the contact options (the one list; SPEC §4, §10).
fn contact_fields(o: &mut ContactOptions) -> Fields<'_, 9> {
    [
        ("window", &mut o.window),
        ("node_spacing", &mut o.node_spacing),
        ("n_max", &mut o.n_max),
        ("tread_moment", &mut o.tread_moment),
        ("tol", &mut o.tol),
        ("max_iterations", &mut o.max_iterations),
        ("method", &mut o.method),
        ("drum_radius", &mut o.machine.drum_radius),
        ("direction", &mut o.machine.direction),
    ]
}

/// The keyword names of the time-stepping options beyond the contact's (SPEC §5).
fn rolling_fields(o: &mut RollingOptions) -> Fields<'_, 7> {
    [
        ("dt", &mut o.dt),
        ("revolutions", &mut o.analyse_revolutions),
        ("steady_tol", &mut o.steady_tol),
        ("max_revolutions", &mut o.max_revolutions),
        ("n_harmonics", &mut o.n_harmonics),
        ("with_contact", &mut o.with_contact),
        ("periodic_start", &mut o.start),
    ]
}

/// The defaults as a dict (name -> value) from the core's `Default`s.
fn defaults_dict<'py>(
    py: Python<'py>,
    fields: &[(&'static str, &mut dyn Field)],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (name, f) in fields {
        d.set_item(*name, f.get(py)?)?;
    }
    Ok(d)
}

/// `CONTACT_DEFAULTS`: every contact keyword and its default, from
/// `ContactOptions::default()`.
pub fn contact_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let mut o = ContactOptions::default();
    defaults_dict(py, &contact_fields(&mut o))
}

/// `ROLLING_DEFAULTS`: every time-stepping keyword beyond the contact's and its
/// default, from `RollingOptions::default()`.
pub fn rolling_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let mut o = RollingOptions::default();
    defaults_dict(py, &rolling_fields(&mut o))
}

/// The keyword options (`**options`) of one binding call, read group by group into
/// the core's option structs, which hold the defaults. A keyword set to None keeps
/// its default; a keyword no group of the call reads is a ParameterError.
pub struct Options<'py> {
    given: Bound<'py, PyDict>,
    known: std::cell::RefCell<Vec<&'static str>>,
}

impl<'py> Options<'py> {
    /// The call's `**options` (a copy; None when none were given).
    pub fn new(py: Python<'py>, options: Option<&Bound<'py, PyDict>>) -> PyResult<Self> {
        Ok(Options {
            given: options.map_or_else(|| Ok(PyDict::new(py)), |d| d.copy())?,
            known: std::cell::RefCell::new(Vec::new()),
        })
    }

    /// Read the `fields` whose names `pick` accepts.
    fn read(
        &self,
        fields: &mut [(&'static str, &mut dyn Field)],
        pick: impl Fn(&str) -> bool,
    ) -> PyResult<()> {
        for (name, f) in fields.iter_mut().filter(|(n, _)| pick(n)) {
            self.known.borrow_mut().push(name);
            if let Some(v) = self.given.get_item(*name)? {
                self.given.del_item(*name)?;
                if !v.is_none() {
                    f.set(name, &v)?;
                }
            }
        }
        Ok(())
    }

    /// The contact options (keywords of [`CONTACT_DEFAULTS`](contact_defaults)).
    pub fn contact(&self) -> PyResult<ContactOptions> {
        self.contact_only(&[])
    }

    /// The contact options, reading only the keywords `names` (all if empty); the
    /// others keep their defaults.
    pub fn contact_only(&self, names: &[&str]) -> PyResult<ContactOptions> {
        let mut o = ContactOptions::default();
        self.read(&mut contact_fields(&mut o), |n| {
            names.is_empty() || names.contains(&n)
        })?;
        Ok(o)
    }

    /// The time-stepping options: the contact's and those of
    /// [`ROLLING_DEFAULTS`](rolling_defaults).
    pub fn rolling(&self) -> PyResult<RollingOptions> {
        let mut o = RollingOptions {
            contact: self.contact()?,
            ..RollingOptions::default()
        };
        self.read(&mut rolling_fields(&mut o), |_| true)?;
        Ok(o)
    }

    /// Only `n_harmonics` of the time-stepping options (the fast solver's).
    pub fn n_harmonics(&self) -> PyResult<usize> {
        let mut o = RollingOptions::default();
        self.read(&mut rolling_fields(&mut o), |n| n == "n_harmonics")?;
        Ok(o.n_harmonics)
    }

    /// Refuse any keyword left unread.
    pub fn finish(self) -> PyResult<()> {
        if let Some((key, _)) = self.given.iter().next() {
            let key = key.str()?.to_string();
            let known = self.known.borrow().join(", ");
            return Err(crate::error::to_pyerr(tirering_core::Error::choice(
                &key,
                key.as_str(),
                format!("a keyword of this call: {known}"),
            )));
        }
        Ok(())
    }
}

/// `LIMITS`: the core's size bounds (SPEC §8, `tirering_core::limits`) by their
/// constant names, so that Python checks the same numbers.
pub fn limits(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    use tirering_core::limits::*;
    let d = PyDict::new(py);
    macro_rules! put {
        ($($name:ident),* $(,)?) => { $( d.set_item(stringify!($name), $name)?; )* };
    }
    put!(
        MIN_N_MAX,
        MAX_N_MAX,
        MAX_N_LISTING,
        MIN_NODE_SPACING,
        MAX_NODE_SPACING,
        MAX_DENSE_NODES,
        MIN_DT,
        MAX_STEPS,
        MAX_HARMONICS,
        MAX_ORDERS,
        MAX_REVOLUTIONS,
        MAX_ITERATIONS,
        MAX_BATCH_SAMPLES,
        MAX_SPEEDS,
        MAX_THREADS,
        MAX_TRACE_SAMPLES,
        MAX_STATIC_POINTS,
        MAX_UNBALANCE_MASS,
        MAX_UNBALANCE_RADIUS,
    );
    Ok(d)
}

/// Run a long core call with the GIL released, answering Ctrl-C: the work runs on a
/// scoped thread while this (calling) thread waits in slices of 50 ms and, between
/// them, asks Python for pending signals (`Python::check_signals`). On a
/// KeyboardInterrupt the core is told to stop at its next safe point
/// ([`tirering_core::interrupt`]); once it has returned, the KeyboardInterrupt is
/// raised. Core errors go through the one error map.
pub fn detached<T, F>(py: Python<'_>, work: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> tirering_core::Result<T> + Send,
{
    use std::sync::mpsc;
    use std::time::Duration;
    std::thread::scope(|scope| {
        let (tx, rx) = mpsc::channel();
        let rx = std::sync::Mutex::new(rx);
        scope.spawn(move || {
            // The receiver outlives the scope's threads; a failed send cannot happen.
            let _ = tx.send(work());
        });
        let mut interrupt: Option<PyErr> = None;
        loop {
            let got = py.detach(|| {
                let rx = rx.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
                rx.recv_timeout(Duration::from_millis(50))
            });
            match got {
                Ok(result) => {
                    if let Some(err) = interrupt {
                        tirering_core::interrupt::clear();
                        return Err(err);
                    }
                    return result.map_err(crate::error::to_pyerr);
                }
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if interrupt.is_none()
                        && let Err(err) = py.check_signals()
                    {
                        tirering_core::interrupt::request();
                        interrupt = Some(err);
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => {
                    // The worker panicked (a bug): report it rather than abort.
                    tirering_core::interrupt::clear();
                    return Err(interrupt.unwrap_or_else(|| {
                        pyo3::exceptions::PyRuntimeError::new_err(
                            "internal error in the tirering core (please report)",
                        )
                    }));
                }
            }
        }
    })
}
