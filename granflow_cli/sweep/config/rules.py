"""The rules between keys and tables, each a named function, listed once in :data:`RULES`
(on the tables) and :data:`SCENE_RULES` (once ``output.variables`` is resolved).

A rule is ``rule(config, raw)``: ``config`` is the draft
:class:`~granflow_cli.sweep.config.Config` (every table built and checked key by key),
``raw`` the TOML tables as given (``name in raw``: the table is there).  It returns
nothing, or raises :class:`~.schema.ConfigError` with one line.
"""

from granflow_cli.io.errors import NO_VALUE, toml_value

from .schema import ConfigError
from .tables import BATCH_SCHEDULERS
from .variables import POINT_VARIABLES

_JOB_KEYS = ("cores", "memory", "walltime", "queue", "account", "jobs", "log_directory",
             "job_extra_directives", "job_script_prologue", "interface")


def depth_needs_alpha_pa_and_rho_s(config, raw):
    m = config.material
    if m is not None and (m.alpha_pa is None) != (m.rho_s is None):
        missing, given = ("rho_s", "alpha_pa") if m.rho_s is None else ("alpha_pa", "rho_s")
        raise ConfigError(f"material.{missing}", NO_VALUE,
                          f"missing: the depth H needs both alpha_pa and rho_s (material.{given} "
                          "is given)")


def one_velocity_scale(config, raw):
    table = raw.get("velocity", {})
    if "gamma_s_prime" in table and "gamma_b" in table:
        raise ConfigError("velocity.gamma_b", table["gamma_b"],
                          "give only one of velocity.gamma_s_prime and velocity.gamma_b "
                          "(the ratio fixes the other)")


def phi_bvp_alpha_only_in_fixed_alpha_mode(config, raw):
    table = raw.get("phi_bvp", {})
    if config.phi_bvp is None:
        return
    if config.phi_bvp.mode == "fixed_alpha" and "alpha" not in table:
        raise ConfigError("phi_bvp.alpha", NO_VALUE,
                          'missing: mode = "fixed_alpha" needs alpha (alpha* > 0, e.g. 1e-9)')
    if config.phi_bvp.mode != "fixed_alpha" and "alpha" in table:
        raise ConfigError("phi_bvp.alpha", table["alpha"],
                          'only with mode = "fixed_alpha": in regular mode alpha* is solved for')


def one_phi_tolerance(config, raw):
    """``[accuracy] rtol`` sets the phi solve's tolerance: it cannot take phi_bvp.tol too."""
    if "rtol" in raw.get("accuracy", {}) and "tol" in raw.get("phi_bvp", {}):
        raise ConfigError("phi_bvp.tol", raw["phi_bvp"]["tol"],
                          "given together with accuracy.rtol, which sets the phi solve's "
                          "tolerance; give one of phi_bvp.tol and accuracy.rtol")


def address_with_distributed_only(config, raw):
    table, compute = raw.get("compute", {}), config.compute
    if "address" in table and compute.scheduler != "distributed":
        raise ConfigError("compute.address", table["address"], 'only with scheduler = "distributed"')
    if compute.scheduler == "distributed" and compute.address is None:
        raise ConfigError("compute.address", NO_VALUE,
                          'missing: scheduler = "distributed" needs the address of a running '
                          'dask scheduler, e.g. "tcp://10.0.0.5:8786"')


def no_workers_when_synchronous(config, raw):
    if "workers" in raw.get("compute", {}) and config.compute.scheduler == "synchronous":
        raise ConfigError("compute.workers", config.compute.workers,
                          'has no effect with scheduler = "synchronous" (one process, one thread)')


def job_keys_with_batch_schedulers_only(config, raw):
    table = raw.get("compute", {})
    for name in _JOB_KEYS:
        if name in table and config.compute.scheduler not in BATCH_SCHEDULERS:
            raise ConfigError(f"compute.{name}", table[name],
                              'only with scheduler = "slurm" or "pbs" (a batch-job option)')


def explicit_grid_alone(config, raw):
    table = raw.get("grid", {})
    for other in ("n_y", "spacing"):
        if "y" in table and other in table:
            raise ConfigError("grid.y", table["y"], f"given together with grid.{other}; give "
                              "either the nodes y or n_y (and spacing)")


def y_m_axis_has_no_closures(config, raw):
    if config.has_theta:
        return
    if config.phi_bvp is not None:
        raise ConfigError("phi_bvp", NO_VALUE,
                          "needs sweep.theta: the numerical phi is solved per inclination "
                          "(a y_m axis has no phi_max, phi_bar)")
    if "closure" in raw:
        raise ConfigError("closure", raw["closure"],
                          "has no effect with sweep.y_m: remove it or sweep theta instead")
    if config.material is not None and config.material.gives_eta:
        raise ConfigError("material", raw["material"],
                          "eta from (10b) needs sweep.theta; with sweep.y_m give sweep.eta")


def regular_mode_takes_no_material_alpha(config, raw):
    """The regular mode solves for alpha*: it cannot take one from [material] as well."""
    p, m = config.phi_bvp, config.material
    if p is not None and p.mode == "regular" and m is not None and m.alpha is not None:
        mode = toml_value(p.mode) + ("" if "mode" in raw["phi_bvp"] else " (the default)")
        raise ConfigError("material.alpha", raw["material"]["alpha"],
                          f"given together with phi_bvp.mode = {mode}, which solves for alpha*; "
                          'remove material.alpha, or use phi_bvp.mode = "fixed_alpha"')


def one_l_star(config, raw):
    """l* is given once: sweep.l (an axis) or phi_bvp.l; a material.l agrees with it."""
    sweep_l, bvp_l = config.l, raw.get("phi_bvp", {}).get("l")
    if sweep_l is not None:
        if config.phi_bvp is None:
            raise ConfigError("sweep.l", raw["sweep"]["l"], "needs a [phi_bvp] table: l* is "
                              "an axis of the numerical phi solves")
        if bvp_l is not None:
            raise ConfigError("phi_bvp.l", bvp_l, "given together with sweep.l, which makes l* "
                              "an axis; give l* in one place")
    m = config.material
    if m is None or m.l is None:
        return
    if sweep_l is not None and sweep_l.values != (m.l,):
        raise ConfigError("material.l", raw["material"]["l"],
                          f"disagrees with sweep.l = {toml_value(raw['sweep']['l'])}: one l* "
                          "serves (10b) and the numerical phi; give it in one place")
    if sweep_l is None and config.phi_bvp is not None and config.phi_bvp.l != m.l:
        raise ConfigError("material.l", raw["material"]["l"],
                          f"disagrees with phi_bvp.l = {toml_value(bvp_l)}: one l* serves (10b) "
                          "and the numerical phi; give it in one place")


def eta_bvp_needs_theta_phi_bvp_and_mu_s(config, raw):
    """``sweep.eta = "bvp"``: eta by (10b) with the alpha* the numerical phi solved for."""
    if not config.eta_bvp:
        return
    if not config.has_theta:
        raise ConfigError("sweep.eta", "bvp", "needs sweep.theta: alpha* is solved per "
                          "inclination (with sweep.y_m give eta values)")
    if config.phi_bvp is None:
        raise ConfigError("phi_bvp", NO_VALUE, 'missing: sweep.eta = "bvp" takes alpha* from '
                          "the numerical phi: add a [phi_bvp] table")
    if config.material is None or config.material.mu_s is None:
        raise ConfigError("material.mu_s", NO_VALUE, 'missing: sweep.eta = "bvp" takes eta '
                          "from (10b), which needs mu_s")
    if config.material.alpha is not None:
        raise ConfigError("material.alpha", raw["material"]["alpha"], 'given together with '
                          'sweep.eta = "bvp", which takes alpha* from the numerical phi; remove '
                          "material.alpha")


def full_model_on_numerical_phi_needs_mu_s(config, raw):
    if config.velocity.full and config.phi_bvp is not None and (
            config.material is None or config.material.mu_s is None):
        raise ConfigError("material.mu_s", NO_VALUE,
                          f"missing: velocity.model = {toml_value(config.velocity.model)} solves "
                          "the full model on the numerical phi of [phi_bvp] too, which needs mu_s")


def hdf5_copy_has_its_own_name(config, raw):
    output = config.output
    if "netcdf" in output.formats and "hdf5" in output.formats and \
            output.netcdf_path.suffix.lower() == ".h5":
        raise ConfigError("output.path", str(output.path),
                          "ends in .h5, which is where the hdf5 copy goes; use a .nc name")


#: The rules on the tables, in the order they are applied.
RULES = (depth_needs_alpha_pa_and_rho_s, one_velocity_scale,
         phi_bvp_alpha_only_in_fixed_alpha_mode, one_phi_tolerance,
         address_with_distributed_only,
         no_workers_when_synchronous, job_keys_with_batch_schedulers_only, explicit_grid_alone,
         y_m_axis_has_no_closures, regular_mode_takes_no_material_alpha, one_l_star,
         eta_bvp_needs_theta_phi_bvp_and_mu_s, full_model_on_numerical_phi_needs_mu_s,
         hdf5_copy_has_its_own_name)


# ---------------------------------------------------------------------------------------
def _wants_points(config):
    return any(config.wants(v) for v in POINT_VARIABLES)


def points_need_ratio(config, raw):
    if _wants_points(config) and config.ratio is None:
        raise ConfigError("sweep.ratio", NO_VALUE,
                          "missing: the ratios gamma_b / gamma_s' to sweep (or ask only for "
                          "phi variables in output.variables)")


def points_need_one_eta(config, raw):
    if not _wants_points(config):
        return
    m = config.material
    if config.eta_from == "axis" and m is not None and m.gives_eta:
        raise ConfigError("sweep.eta", raw["sweep"]["eta"],
                          "given together with material.mu_s, l, alpha, which set eta by "
                          "(10b); remove one of them")
    if config.eta_from is None:
        missing = "material" if m is None else next(
            f"material.{k}" for k in ("mu_s", "l", "alpha") if getattr(m, k) is None)
        raise ConfigError("sweep.eta", NO_VALUE,
                          f"missing: give sweep.eta, or [material] mu_s, l and alpha for eta "
                          f"by (10b) ({missing} is absent)")


def depth_needs_alpha_star(config, raw):
    m = config.material
    if m is not None and m.gives_depth and config.phi_bvp is None and m.alpha is None:
        raise ConfigError("material.alpha_pa", m.alpha_pa,
                          "the depth H needs alpha*: give material.alpha or a [phi_bvp] table")


#: The rules that need the resolved ``output.variables``, in the order they are applied.
SCENE_RULES = (points_need_ratio, points_need_one_eta, depth_needs_alpha_star)
