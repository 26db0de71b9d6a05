//! `alhazen.unwrap` and `alhazen.ball`: mirror-ball light probes, numpy
//! float32 images in and out, through `alhazen::unwrap` and
//! `alhazen::ball` as the CLI runs them (the same defaults: the map size
//! from the ball's radius, the GPU's precision from the adapter), so that
//! the results are the CLI's bit for bit. The Python half
//! (`alhazen/_probe.py`) checks the types and spreads the per-photo
//! arguments; the values are checked here by the library.

use alhazen::probe::{
    BallView, Camera, Image, Photo, Silhouette, default_map_size, rotation_from_angles,
};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::common::{detached, open_gpu, parse_backend, py_err};

/// A (height, width, 3 or 4) float32 array as an [`Image`]; `name` is the
/// argument's, for the message.
fn image(array: &PyReadonlyArray3<'_, f32>, name: &str) -> PyResult<Image> {
    let shape = array.shape();
    let (h, w, c) = (shape[0], shape[1], shape[2]);
    let data = array
        .as_slice()
        .map_err(|_| PyValueError::new_err(format!("{name}: the array is not contiguous")))?
        .to_vec();
    let side = |v: usize| {
        u32::try_from(v)
            .map_err(|_| PyValueError::new_err(format!("{name}: {v} pixels is too many")))
    };
    Image::new(side(w)?, side(h)?, side(c)?, data).map_err(|e| {
        PyValueError::new_err(format!(
            "{name}: {}",
            e.to_string().trim_start_matches("invalid input: ")
        ))
    })
}

/// The camera of a photo of `w × h`: its focal length in pixels, or its
/// horizontal field of view in degrees, and yaw, pitch, roll in degrees.
fn camera(
    (w, h): (u32, u32),
    focal: Option<f64>,
    fov: Option<f64>,
    (yaw, pitch, roll): (f64, f64, f64),
) -> alhazen::Result<Camera> {
    let camera = match (focal, fov) {
        (Some(f), _) => Camera::new(w, h, f)?,
        (None, Some(fov)) => Camera::from_fov(w, h, fov)?,
        (None, None) => {
            return Err(alhazen::Error::InvalidInput(
                "focal or fov: give one of them".into(),
            ));
        }
    };
    Ok(camera.with_rotation(rotation_from_angles(yaw, pitch, roll)?))
}

/// A silhouette from 3 numbers (circle CX, CY, R) or 5 (ellipse CX, CY,
/// A, B, ANGLE_DEG).
fn silhouette(v: &[f64]) -> PyResult<Silhouette> {
    match *v {
        [cx, cy, r] => Ok(Silhouette::Circle {
            centre: [cx, cy],
            radius: r,
        }),
        [cx, cy, a, b, angle] => Ok(Silhouette::Ellipse {
            centre: [cx, cy],
            semi_axes: [a, b],
            angle_deg: angle,
        }),
        _ => Err(PyValueError::new_err(format!(
            "ball: expected (cx, cy, r) or an ellipse (cx, cy, a, b, angle_deg), got {} numbers",
            v.len()
        ))),
    }
}

/// A float32 (height, width, channels) array of `image`.
fn array<'py>(py: Python<'py>, image: Image) -> PyResult<Bound<'py, numpy::PyArray3<f32>>> {
    let shape = [
        image.height as usize,
        image.width as usize,
        image.channels as usize,
    ];
    PyArray1::from_vec(py, image.data).reshape(shape)
}

#[pyfunction]
#[pyo3(signature = (photos, balls, focals, fovs, angles, size, backend))]
#[expect(
    clippy::too_many_arguments,
    reason = "one argument per keyword of alhazen.unwrap"
)]
pub fn probe_unwrap<'py>(
    py: Python<'py>,
    photos: Vec<PyReadonlyArray3<'py, f32>>,
    balls: Vec<Vec<f64>>,
    focals: Vec<Option<f64>>,
    fovs: Vec<Option<f64>>,
    angles: Vec<(f64, f64, f64)>,
    size: Option<(u32, u32)>,
    backend: &str,
) -> PyResult<Bound<'py, numpy::PyArray3<f32>>> {
    let backend = parse_backend(backend)?;
    let n = photos.len();
    if [balls.len(), focals.len(), fovs.len(), angles.len()] != [n; 4] {
        return Err(PyValueError::new_err(
            "one ball, focal length or field of view, and rotation per photo",
        ));
    }
    let images: Vec<Image> = photos
        .iter()
        .enumerate()
        .map(|(k, p)| {
            image(
                p,
                &if n == 1 {
                    "photo".to_string()
                } else {
                    format!("photo[{k}]")
                },
            )
        })
        .collect::<PyResult<_>>()?;
    let mut list = Vec::with_capacity(n);
    for (k, image) in images.iter().enumerate() {
        let camera =
            camera((image.width, image.height), focals[k], fovs[k], angles[k]).map_err(py_err)?;
        list.push(Photo {
            image,
            camera,
            ball: silhouette(&balls[k])?,
        });
    }
    let size = match size {
        Some((w, h)) => [w, h],
        None => default_map_size(list.iter().map(|p| p.ball.major()).fold(0.0, f64::max)),
    };
    let mut gpu = open_gpu(py, backend)?;
    let map = detached(py, || {
        alhazen::unwrap(&list, size, backend, gpu.as_mut())
            .map(|u| u.map)
            .map_err(py_err)
    })?;
    array(py, map)
}

#[pyfunction]
#[pyo3(signature = (env, distance, focal, fov, angles, size))]
pub fn probe_ball<'py>(
    py: Python<'py>,
    env: PyReadonlyArray3<'py, f32>,
    distance: f64,
    focal: Option<f64>,
    fov: Option<f64>,
    angles: (f64, f64, f64),
    size: (u32, u32),
) -> PyResult<Bound<'py, numpy::PyArray3<f32>>> {
    let env = image(&env, "env")?;
    let camera = camera(size, focal, fov, angles).map_err(py_err)?;
    let view = BallView::on_axis(distance).map_err(py_err)?;
    let photo = detached(py, || alhazen::ball(&env, &view, &camera).map_err(py_err))?;
    array(py, photo)
}
