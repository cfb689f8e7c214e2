//! Pieces shared by several subcommands: backend flag, scene loading, vector parsing.

use std::path::{Path, PathBuf};

use anyhow::Context;
use glam::DVec3;

/// The `--backend` flag.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendArg {
    /// Vulkan first, GL fallback.
    #[default]
    Auto,
    /// Vulkan only (lavapipe on machines without a GPU).
    Vulkan,
    /// OpenGL/EGL only (llvmpipe on machines without a GPU).
    Gl,
}

impl From<BackendArg> for renderer::Backend {
    fn from(arg: BackendArg) -> Self {
        match arg {
            BackendArg::Auto => renderer::Backend::Auto,
            BackendArg::Vulkan => renderer::Backend::Vulkan,
            BackendArg::Gl => renderer::Backend::Gl,
        }
    }
}

/// Open a renderer on the chosen backend, with a hint when none is available.
pub fn open_renderer(backend: BackendArg) -> anyhow::Result<renderer::Renderer> {
    renderer::Renderer::new(backend.into()).context(
        "cannot start the renderer (hint: `apt-get install mesa-vulkan-drivers libvulkan1` \
         gives a software Vulkan driver; `--backend gl` uses OpenGL/EGL)",
    )
}

/// Load a scene file (JSON, glTF, GLB or OBJ), or the built-in thesis rooms when `path` is `None`.
pub fn load_scene(path: Option<&Path>) -> anyhow::Result<scenes::SceneDocument> {
    match path {
        Some(path) => {
            scenes::load_path(path).with_context(|| format!("cannot load scene {}", path.display()))
        }
        None => scenes::default_scene().context("cannot load the built-in scene"),
    }
}

/// Parse `X,Y,Z` into a vector (for `--eye` and `--look-at`).
pub fn parse_vec3(text: &str) -> Result<DVec3, String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let [x, y, z] = parts.as_slice() else {
        return Err(format!(
            "expected X,Y,Z (three comma-separated numbers), got `{text}`"
        ));
    };
    let parse = |s: &str| -> Result<f64, String> {
        let v: f64 = s.parse().map_err(|_| format!("`{s}` is not a number"))?;
        if v.is_finite() {
            Ok(v)
        } else {
            Err(format!("`{s}` is not finite"))
        }
    };
    Ok(DVec3::new(parse(x)?, parse(y)?, parse(z)?))
}

/// Make sure `dir` exists and is a folder we can write into.
pub fn prepare_output_dir(dir: &Path) -> anyhow::Result<PathBuf> {
    if dir.exists() && !dir.is_dir() {
        anyhow::bail!("output path {} exists and is not a folder", dir.display());
    }
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output folder {}", dir.display()))?;
    Ok(dir.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_vec3_accepts_three_numbers_and_rejects_others() {
        assert_eq!(parse_vec3("1, -2.5,3e0"), Ok(DVec3::new(1.0, -2.5, 3.0)));
        assert!(parse_vec3("1,2").is_err());
        assert!(parse_vec3("1,2,x").is_err());
        assert!(parse_vec3("1,2,inf").is_err());
    }
}
