// The control panel (lil-gui): every parameter of the selected cloth (its fabric in physical
// units, with the seed's per-spring values behind an "expert" fold; its thickness and
// self-collision too), contact between cloths and its friction, the wind, the integrator, the
// clock, scenes, obstacles (and their spin) and pins. Values follow the server's state messages; a change
// made here is sent as a command, and a refusal shows as a message.
import GUI from 'lil-gui';
import { command } from './protocol.js';

const MATERIALS = ['canvas', 'silk', 'knit', 'rubber'];
const METHODS = ['explicit_euler', 'symplectic_euler', 'velocity_verlet', 'rk4', 'dopri5', 'backward_euler', 'bdf2', 'implicit_midpoint'];
const PIN_PRESETS = ['none', 'top_corners', 'top_edge', 'nail'];
const WIND_MODELS = ['viscous', 'aerodynamic'];
const DEG = Math.PI / 180;

export class Panel {
  /**
   * @param {Connection} connection
   * @param {Interaction} interaction
   * @param {function(string, string)} notify notify(kind, text): kind "error", "warning" or "info"
   */
  constructor(connection, interaction, notify) {
    this.connection = connection;
    this.interaction = interaction;
    this.notify = notify;
    this.state = null;
    const p = (this.params = {
      scene: '', cloth: 0, material: 'canvas', pins: 'top_corners',
      fabric: 'canvas', fabric_source: '', density: 0.35, stretch_u: 3000, stretch_v: 3000, fabric_shear: 300,
      bending_u: 300, bending_v: 300, stretch_damping: 0.03, buckling: true,
      structural_k: 1000, structural_c: 0.1, shear_k: 1000, shear_c: 0.1, flex_k: 100, flex_c: 0.01,
      mass: 0.001, gravity: -9.8, damping: 0, thickness_mm: 5, self_collision: true,
      contact_between: true, contact_static: 0.3, contact_kinetic: 0.25, spin: 0,
      wind: false, wind_model: 'viscous', wind_speed: 3, wind_azimuth: 90, wind_elevation: 0, wind_coefficient: 0.01,
      method: 'rk4', dt: 1 / 600, auto_substeps: true, substeps: 10, tolerance: 1e-6, newton_tolerance: 1e-6, newton_iterations: 20,
      newton_must_converge: true, linear_solver: 'cholesky', cg_tolerance: 1e-3,
      obstacle: -1, mode: 'translate',
      pause: () => this.send('pause'), resume: () => this.send('resume'), step: () => this.send('step', { frames: 1 }),
      reset: () => this.send('reset', this.clothField()),
      add_sphere: () => this.addObstacle({ shape: 'sphere', center: [0, 0.2, 0.4], radius: 0.2 }),
      add_box: () => this.addObstacle({ shape: 'box', center: [0, -0.3, 0.4], half_extents: [0.3, 0.15, 0.3] }),
      add_cylinder: () => this.addObstacle({ shape: 'cylinder', center: [0, -0.4, 0.4], radius: 0.3, half_height: 0.05 }),
      add_plane: () => this.addObstacle({ shape: 'plane', center: [0, -1.2, 0], normal: [0, 1, 0] }),
      remove_obstacle: () => p.obstacle >= 0 && this.send('remove_obstacle', { obstacle: p.obstacle }),
    });
    const gui = (this.gui = new GUI({ title: 'Drape' }));
    this.sceneController = gui.add(p, 'scene', ['']).name('scene').onChange((name) => name && this.send('load_scene', { name }));
    this.clothController = gui.add(p, 'cloth', [0]).name('cloth').onChange(() => this.fromState());

    const cloth = gui.addFolder('Cloth');
    // The fabric in physical units (README, "Fabric in physical units"); bending shown in µN·m.
    const fabric = cloth.addFolder('Fabric');
    this.fabricController = fabric.add(p, 'fabric', ['canvas']).name('preset')
      .onChange((preset) => this.send('set_params', { ...this.clothField(), fabric: { preset } }));
    fabric.add(p, 'fabric_source').name('source').disable();
    const member = (key, name, lo, hi, label, scale = 1) => fabric.add(p, key, lo, hi).name(label)
      .onFinishChange((v) => this.send('set_params', { ...this.clothField(), fabric: { [name]: v * scale } }));
    member('density', 'density', 0.01, 2, 'density (kg/m²)');
    member('stretch_u', 'stretch_u', 1, 1e4, 'stretch u, warp (N/m)');
    member('stretch_v', 'stretch_v', 1, 1e4, 'stretch v, weft (N/m)');
    member('fabric_shear', 'shear', 0.1, 1000, 'shear (N/m)');
    member('bending_u', 'bending_u', 0.1, 1000, 'bending u (µN·m)', 1e-6);
    member('bending_v', 'bending_v', 0.1, 1000, 'bending v (µN·m)', 1e-6);
    member('stretch_damping', 'stretch_damping', 0, 1, 'stretch damping (N·s/m)');
    // Buckling (README, "Buckling"): compressed cells give way instead of resisting as in tension.
    fabric.add(p, 'buckling').name('buckling')
      .onChange((buckling) => this.send('set_params', { ...this.clothField(), fabric: { buckling } }));
    // The seed's per-spring model: a material preset, or springs that override a fabric's.
    const expert = cloth.addFolder('Expert: per-spring values');
    expert.close();
    expert.add(p, 'material', MATERIALS).name('material').onChange((preset) => this.send('set_material', { ...this.clothField(), preset }));
    const springs = (key, label) => {
      expert.add(p, `${key}_k`, 0, 1e5).name(`${label} k (N/m)`).onFinishChange(() => this.sendSprings(key));
      expert.add(p, `${key}_c`, 0, 10).name(`${label} c (N·s/m)`).onFinishChange(() => this.sendSprings(key));
    };
    springs('structural', 'structural');
    springs('shear', 'shear');
    springs('flex', 'flex');
    expert.add(p, 'mass', 1e-5, 1).name('particle mass (kg)').onFinishChange((v) => this.send('set_params', { ...this.clothField(), particle_mass: v }));
    cloth.add(p, 'gravity', -30, 30).name('gravity y (m/s²)').onFinishChange((v) => this.send('set_params', { ...this.clothField(), gravity: [0, v, 0] }));
    cloth.add(p, 'damping', 0, 1).name('global damping (N·s/m)').onFinishChange((v) => this.send('set_params', { ...this.clothField(), damping: v }));
    cloth.add(p, 'pins', PIN_PRESETS).name('pins').onChange((preset) => this.send('pin', { cloth: p.cloth, preset }));
    cloth.add(p, 'thickness_mm', 0.1, 50).decimals(2).name('thickness (mm)').onFinishChange((v) => this.send('set_params', { ...this.clothField(), thickness: v / 1000 }));
    cloth.add(p, 'self_collision').name('self-collision').onChange((v) => this.send('set_params', { ...this.clothField(), self_collision: v }));
    cloth.add(p, 'reset').name('reset cloth');

    // Contact between cloths, and the friction between layers (of one cloth or of two).
    const contact = gui.addFolder('Contact');
    contact.add(p, 'contact_between').name('between cloths').onChange(() => this.sendContact());
    contact.add(p, 'contact_static', 0, 2).name('static friction μs').onFinishChange(() => this.sendContact());
    contact.add(p, 'contact_kinetic', 0, 2).name('kinetic friction μk').onFinishChange(() => this.sendContact());

    const wind = gui.addFolder('Wind');
    wind.add(p, 'wind').name('wind on').onChange(() => this.sendWind());
    wind.add(p, 'wind_model', WIND_MODELS).name('wind model').onChange(() => this.sendWind());
    wind.add(p, 'wind_speed', 0, 40).name('wind speed (m/s)').onFinishChange(() => this.sendWind());
    wind.add(p, 'wind_azimuth', -180, 180, 1).name('direction (°)').onFinishChange(() => this.sendWind());
    wind.add(p, 'wind_elevation', -90, 90, 1).name('elevation (°)').onFinishChange(() => this.sendWind());
    wind.add(p, 'wind_coefficient', 0, 5).name('coefficient').onFinishChange(() => this.sendWind());

    const integrator = gui.addFolder('Integrator');
    integrator.add(p, 'method', METHODS).name('method').onChange(() => this.sendIntegrator());
    integrator.add(p, 'dt', 1e-6, 0.05).name('dt (s)').onFinishChange(() => this.sendIntegrator());
    integrator.add(p, 'auto_substeps').name('auto substeps').onChange(() => this.sendIntegrator());
    integrator.add(p, 'substeps', 1, 1000, 1).name('substeps').onFinishChange(() => this.sendIntegrator());
    integrator.add(p, 'tolerance', 1e-10, 1e-2).name('tolerance (m)').onFinishChange(() => this.sendIntegrator());
    integrator.add(p, 'newton_tolerance', 1e-12, 1e-1).name('Newton tolerance (m)').onFinishChange(() => this.sendIntegrator());
    integrator.add(p, 'newton_iterations', 1, 1000, 1).name('Newton iterations').onFinishChange(() => this.sendIntegrator());
    integrator.add(p, 'newton_must_converge').name('Newton must converge').onChange(() => this.sendIntegrator());
    integrator.add(p, 'linear_solver', ['cholesky', 'cg']).name('linear solver').onChange(() => this.sendIntegrator());
    integrator.add(p, 'cg_tolerance', 1e-12, 0.5).name('CG tolerance').onFinishChange(() => this.sendIntegrator());

    const run = gui.addFolder('Run');
    run.add(p, 'pause').name('pause');
    run.add(p, 'resume').name('resume');
    run.add(p, 'step').name('step one frame');

    const obstacles = gui.addFolder('Obstacles');
    obstacles.add(p, 'add_sphere').name('add sphere');
    obstacles.add(p, 'add_box').name('add box');
    obstacles.add(p, 'add_cylinder').name('add cylinder');
    obstacles.add(p, 'add_plane').name('add plane');
    this.obstacleController = obstacles.add(p, 'obstacle', { none: -1 }).name('selected').onChange((id) => interaction.select(id >= 0 ? id : null));
    obstacles.add(p, 'mode', ['translate', 'scale', 'rotate']).name('drag mode').onChange((mode) => interaction.setMode(mode));
    // The selected obstacle's spin about the vertical through its centre, in revolutions per second.
    obstacles.add(p, 'spin', -5, 5, 0.1).name('spin (rev/s)').onFinishChange((rev) => p.obstacle >= 0
      && this.send('update_obstacle', { obstacle: p.obstacle, angular_velocity: [0, 2 * Math.PI * rev, 0] }));
    obstacles.add(p, 'remove_obstacle').name('remove selected');
  }

  clothField() {
    return this.state && this.state.cloths.length > 1 ? { cloth: this.params.cloth } : {};
  }

  async send(type, fields = {}) {
    try {
      return await this.connection.request(command(type, fields));
    } catch (error) {
      this.notify('error', error.message);
      return null;
    }
  }

  async addObstacle(fields) {
    const reply = await this.send('add_obstacle', fields);
    if (reply) this.interaction.select(reply.obstacle);
  }

  sendSprings(key) {
    const p = this.params;
    this.send('set_params', { ...this.clothField(), [key]: { stiffness: p[`${key}_k`], damping: p[`${key}_c`] } });
  }

  sendWind() {
    const p = this.params;
    const speed = p.wind ? p.wind_speed : 0;
    const az = p.wind_azimuth * DEG;
    const el = p.wind_elevation * DEG;
    const velocity = [speed * Math.cos(el) * Math.cos(az), speed * Math.sin(el), speed * Math.cos(el) * Math.sin(az)];
    this.send('set_params', {
      ...this.clothField(),
      wind: { model: p.wind ? p.wind_model : 'none', velocity, coefficient: p.wind_coefficient },
    });
  }

  sendContact() {
    const p = this.params;
    this.send('set_cloth_contact', { enabled: p.contact_between, static_friction: p.contact_static, kinetic_friction: p.contact_kinetic });
  }

  sendIntegrator() {
    const p = this.params;
    this.send('set_integrator', {
      method: p.method, dt: p.dt, substeps: p.auto_substeps ? 'auto' : Math.round(p.substeps), tolerance: p.tolerance,
      newton_tolerance: p.newton_tolerance, newton_iterations: Math.round(p.newton_iterations),
      newton_must_converge: p.newton_must_converge, linear_solver: p.linear_solver, cg_tolerance: p.cg_tolerance,
    });
  }

  /** A new state from the server: the panel shows it (leaving alone a field being edited). */
  setState(state) {
    this.state = state;
    const clothIds = state.cloths.map((c) => c.id);
    if (!clothIds.includes(this.params.cloth) && clothIds.length) this.params.cloth = clothIds[0];
    this.clothController.options(Object.fromEntries(state.cloths.map((c) => [c.name ? `${c.id}: ${c.name}` : `${c.id}`, c.id])))
      .onChange(() => this.fromState());
    this.clothController.setValue(this.params.cloth);
    this.sceneController.options(['', ...state.scenes]).onChange((name) => name && this.send('load_scene', { name }));
    this.fabricController.options(['custom', ...state.fabric_presets.map((f) => f.name)])
      .onChange((preset) => preset !== 'custom' && this.send('set_params', { ...this.clothField(), fabric: { preset } }));
    this.params.scene = state.scenes.includes(state.scene) ? state.scene : '';
    this.sceneController.updateDisplay();
    const obstacles = { none: -1 };
    for (const o of state.obstacles) obstacles[`${o.id}: ${o.shape}`] = o.id;
    if (!state.obstacles.some((o) => o.id === this.params.obstacle)) this.params.obstacle = -1;
    this.obstacleController.options(obstacles).onChange((id) => this.interaction.select(id >= 0 ? id : null));
    this.obstacleController.setValue(this.params.obstacle);
    this.fromState();
  }

  fromState() {
    const state = this.state;
    if (!state) return;
    const p = this.params;
    const c = state.cloths.find((x) => x.id === p.cloth) ?? state.cloths[0];
    const editing = document.activeElement && this.gui.domElement.contains(document.activeElement);
    if (c && !editing) {
      if (c.material !== 'custom') p.material = c.material;
      p.pins = c.pins;
      // A fabric's springs are the lattice's (along u), unless given per spring.
      const lattice = { structural: 'structural_u', shear: 'shear_uv', flex: 'flex_u' };
      for (const key of ['structural', 'shear', 'flex']) {
        const spring = c[key] ?? c.lattice[lattice[key]];
        p[`${key}_k`] = spring.stiffness;
        p[`${key}_c`] = spring.damping;
      }
      if (c.fabric) {
        const f = c.fabric;
        p.fabric = f.preset ?? 'custom';
        const preset = state.fabric_presets.find((x) => x.name === f.preset);
        p.fabric_source = preset ? preset.source : 'edited';
        p.density = f.density;
        p.stretch_u = f.stretch_u;
        p.stretch_v = f.stretch_v;
        p.fabric_shear = f.shear;
        p.bending_u = f.bending_u * 1e6;
        p.bending_v = f.bending_v * 1e6;
        p.stretch_damping = f.stretch_damping;
        p.buckling = f.buckling;
      } else {
        p.fabric = 'custom';
        p.fabric_source = 'per-spring values (expert)';
      }
      p.mass = c.particle_mass;
      p.gravity = c.gravity[1];
      p.damping = c.damping;
      const [x, y, z] = c.wind.velocity;
      const speed = Math.hypot(x, y, z);
      p.wind = c.wind.model !== 'none' && speed > 0;
      if (c.wind.model !== 'none') p.wind_model = c.wind.model;
      if (speed > 0) {
        p.wind_speed = speed;
        p.wind_azimuth = Math.round(Math.atan2(z, x) / DEG);
        p.wind_elevation = Math.round(Math.asin(y / speed) / DEG);
      }
      p.wind_coefficient = c.wind.coefficient;
      p.thickness_mm = c.thickness * 1000;
      p.self_collision = c.self_collision;
    }
    const o = state.obstacles.find((x) => x.id === p.obstacle);
    if (!editing) {
      p.contact_between = state.cloth_contact.enabled;
      p.contact_static = state.cloth_contact.static_friction;
      p.contact_kinetic = state.cloth_contact.kinetic_friction;
      p.spin = o ? o.angular_velocity[1] / (2 * Math.PI) : 0;
      const s = state.integrator;
      p.method = s.method;
      p.dt = s.dt;
      p.auto_substeps = s.substeps === 'auto';
      if (s.substeps !== 'auto') p.substeps = s.substeps;
      p.tolerance = s.tolerance;
      p.newton_tolerance = s.newton_tolerance;
      p.newton_iterations = s.newton_iterations;
      p.newton_must_converge = s.newton_must_converge;
      p.linear_solver = s.linear_solver;
      p.cg_tolerance = s.cg_tolerance;
      this.gui.controllersRecursive().forEach((controller) => controller.updateDisplay());
    }
  }
}
