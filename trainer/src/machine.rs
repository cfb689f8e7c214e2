//! The machine a benchmark or an experiment ran on, read from `/proc`: the CPU's model and
//! widest vector instructions (a speed figure names its vector width), cores, memory, kernel
//! and load (wall times of a loaded machine are not those of an idle one).

use serde::Serialize;

/// The CPU: model name and the widest vector instructions its flags announce.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cpu {
    /// `model name` of /proc/cpuinfo.
    pub model: String,
    /// "AVX-512" (avx512f), "AVX2", "no AVX2" or "unknown" (no /proc/cpuinfo).
    pub vector_width: String,
}

/// Read /proc/cpuinfo (first processor).
pub fn cpu() -> Cpu {
    let Ok(text) = std::fs::read_to_string("/proc/cpuinfo") else {
        return Cpu {
            model: "unknown".into(),
            vector_width: "unknown".into(),
        };
    };
    cpu_from_cpuinfo(&text)
}

/// [`cpu`] from the text of /proc/cpuinfo.
pub fn cpu_from_cpuinfo(text: &str) -> Cpu {
    let model = field(text, "model name").unwrap_or_else(|| "unknown".into());
    let vector_width = match field(text, "flags") {
        None => "unknown",
        Some(flags) => {
            let has = |f: &str| flags.split_whitespace().any(|x| x == f);
            if has("avx512f") {
                "AVX-512"
            } else if has("avx2") {
                "AVX2"
            } else {
                "no AVX2"
            }
        }
    };
    Cpu {
        model,
        vector_width: vector_width.into(),
    }
}

/// CPU model, logical cores, memory and kernel, as one Markdown-ready line.
pub fn describe() -> String {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = field(&cpuinfo, "model name").unwrap_or_else(|| std::env::consts::ARCH.to_string());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let meminfo = std::fs::read_to_string("/proc/meminfo").unwrap_or_default();
    let memory = field(&meminfo, "MemTotal")
        .and_then(|v| {
            v.split_whitespace()
                .next()
                .and_then(|kib| kib.parse::<f64>().ok())
        })
        .map(|kib| format!("{:.1} GiB RAM", kib / 1024.0 / 1024.0))
        .unwrap_or_else(|| "unknown RAM".into());
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default();
    format!(
        "{model}, {cores} logical cores, {memory}, {} {}",
        std::env::consts::OS,
        kernel.trim()
    )
}

/// The 1, 5 and 15-minute load averages ("unknown" where /proc is missing).
pub fn load_average() -> String {
    let text = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    let parts: Vec<&str> = text.split_whitespace().take(3).collect();
    if parts.len() == 3 {
        parts.join(" / ")
    } else {
        "unknown".into()
    }
}

/// The value of the first `key: value` line of a `/proc` text file.
fn field(text: &str, key: &str) -> Option<String> {
    text.lines().find_map(|line| {
        let (k, v) = line.split_once(':')?;
        (k.trim() == key).then(|| v.trim().to_string())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_are_found_by_key() {
        let text = "processor\t: 0\nmodel name\t: Some CPU @ 2GHz\nMemTotal:  1024 kB\n";
        assert_eq!(
            field(text, "model name").as_deref(),
            Some("Some CPU @ 2GHz")
        );
        assert_eq!(field(text, "MemTotal").as_deref(), Some("1024 kB"));
        assert_eq!(field(text, "missing"), None);
    }

    #[test]
    fn vector_width_from_cpuinfo_flags() {
        let info = |flags: &str| {
            format!(
                "processor\t: 0\nmodel name\t: Test CPU\nflags\t\t: fpu sse2 {flags}\n\nprocessor\t: 1\n"
            )
        };
        let c = cpu_from_cpuinfo(&info("avx avx2 avx512f avx512bw"));
        assert_eq!(
            (c.model.as_str(), c.vector_width.as_str()),
            ("Test CPU", "AVX-512")
        );
        assert_eq!(cpu_from_cpuinfo(&info("avx avx2 fma")).vector_width, "AVX2");
        assert_eq!(cpu_from_cpuinfo(&info("avx")).vector_width, "no AVX2");
        assert_eq!(cpu_from_cpuinfo("").vector_width, "unknown");
    }
}
