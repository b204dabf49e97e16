//! One generated function as Cranelift IR: the nodes of its artifact's graph in id
//! (topological) order, each once, a select as a branch whose blocks compute only what
//! that branch needs (the schedule of `symdyn_codegen::emit::unconditional`, which every
//! build-time target uses), then the stores.
//!
//! Every operation is the build-time code's: `+ - * /`, `sqrt`, `abs` and `-x` are the
//! IEEE instructions rustc emits for them; `powi` is the square-and-multiply chain that
//! LLVM expands `f64::powi` into for a constant exponent; the maths functions, `min`,
//! `max`, `signum` and the tables are calls to the functions of [`crate::helpers`].

use std::collections::{HashMap, HashSet};

use cranelift_codegen::ir::condcodes::FloatCC;
use cranelift_codegen::ir::{
    types, AbiParam, FuncRef, Inst, InstBuilder, MemFlagsData, Signature, StackSlot, StackSlotData,
    StackSlotKind, Value,
};
use cranelift_frontend::FunctionBuilder;
use cranelift_module::{FuncId, Module};

use symdyn_codegen::emit::unconditional;
use symdyn_codegen::ir::{Graph, Id, Node, Op1, Op2};

use crate::helpers::Helper;

/// Where each computed root goes.
#[derive(Clone, Debug)]
pub(crate) enum Store {
    /// Root `k` of the list into `out[k]` of output pointer `ptr`.
    Dense {
        /// Which output pointer (0: the first one after `p`).
        ptr: usize,
        /// The roots, in order.
        roots: Vec<Id>,
    },
    /// Root `k` into `out[slot[k]]`, after the `len` values of `out` are zeroed.
    Scatter {
        /// Which output pointer.
        ptr: usize,
        /// The roots.
        roots: Vec<Id>,
        /// Their slots.
        slots: Vec<usize>,
        /// The length of the output.
        len: usize,
    },
}

impl Store {
    fn roots(&self) -> &[Id] {
        match self {
            Store::Dense { roots, .. } | Store::Scatter { roots, .. } => roots,
        }
    }
}

/// A table's arrays, at addresses that live as long as the compiled code.
pub(crate) struct TableData {
    pub(crate) x: Box<[f64]>,
    pub(crate) y: Box<[f64]>,
    pub(crate) s: Box<[f64]>,
}

/// The helpers declared in the module, by symbol.
pub(crate) struct Imports {
    pub(crate) ids: HashMap<&'static str, FuncId>,
}

impl Imports {
    /// Declares every helper in `module`.
    pub(crate) fn declare<M: Module>(module: &mut M) -> Result<Imports, String> {
        let mut ids = HashMap::new();
        for (name, _) in crate::helpers::symbols() {
            // (pointer arguments, f64 arguments, whether it returns an f64)
            let (ptrs, floats, ret) = match name {
                _ if crate::helpers::is_lanes(name) => (2, 0, false),
                "symdyn_jit_zero" => (2, 0, false),
                "symdyn_jit_table" | "symdyn_jit_table_slope" => (4, 1, true),
                _ if crate::helpers::is_binary(name) => (0, 2, true),
                _ => (0, 1, true),
            };
            let mut sig = module.make_signature();
            sig.params
                .extend((0..ptrs).map(|_| AbiParam::new(types::I64)));
            sig.params
                .extend((0..floats).map(|_| AbiParam::new(types::F64)));
            if ret {
                sig.returns.push(AbiParam::new(types::F64));
            }
            let id = module
                .declare_function(name, cranelift_module::Linkage::Import, &sig)
                .map_err(|e| e.to_string())?;
            ids.insert(name, id);
        }
        Ok(Imports { ids })
    }
}

/// The signature of every generated function: `(t, x, u, p, out...)`.
pub(crate) fn signature<M: Module>(module: &M, outs: usize) -> Signature {
    let mut sig = module.make_signature();
    sig.params.push(AbiParam::new(types::F64));
    for _ in 0..3 + outs {
        sig.params.push(AbiParam::new(types::I64));
    }
    sig
}

/// The translation of one function.
pub(crate) struct Lower<'a, 'b, M: Module> {
    g: &'a Graph,
    b: FunctionBuilder<'b>,
    module: &'a mut M,
    imports: &'a Imports,
    tables: &'a [TableData],
    refs: HashMap<&'static str, FuncRef>,
    /// The value of every node computed so far and visible here.
    vals: Vec<Option<Value>>,
    /// The nodes of `vals`, for the schedule.
    avail: HashSet<Id>,
    /// The nodes computed inside the current branch blocks, to forget on leaving them.
    log: Vec<Id>,
    /// The stack slot of the four-lane calls: 8 operands, 4 results.
    slot: Option<StackSlot>,
}

const TRUSTED: MemFlagsData = MemFlagsData::trusted();

/// Above this many structural zeros a dense output is zeroed by a call, not store by
/// store: the .tir car's parameter Jacobian has 8,000 of them.
const ZERO_CALL_ABOVE: usize = 64;

impl<'a, 'b, M: Module> Lower<'a, 'b, M> {
    /// Emits the whole function body into `b` (whose signature is [`signature`]).
    pub(crate) fn function(
        g: &'a Graph,
        b: FunctionBuilder<'b>,
        module: &'a mut M,
        imports: &'a Imports,
        tables: &'a [TableData],
        stores: &[Store],
    ) -> Result<(), String> {
        let mut l = Lower {
            g,
            b,
            module,
            imports,
            tables,
            refs: HashMap::new(),
            vals: vec![None; g.len()],
            avail: HashSet::new(),
            log: Vec::new(),
            slot: None,
        };
        let entry = l.b.create_block();
        l.b.append_block_params_for_function_params(entry);
        l.b.switch_to_block(entry);
        l.b.seal_block(entry);
        let params = l.b.block_params(entry).to_vec();
        let (t, x, u, p) = (params[0], params[1], params[2], params[3]);
        let outs = &params[4..];
        let roots: Vec<Id> = stores.iter().flat_map(|s| s.roots().to_vec()).collect();
        // Leaves once, in the entry block, so that every branch block sees them.
        for id in g.reachable(&roots) {
            let v = match g.node(id) {
                Node::Const(bits) => Some(l.b.ins().f64const(f64::from_bits(bits))),
                Node::Bool(v) => Some(l.b.ins().iconst(types::I8, i64::from(v))),
                Node::Time => Some(t),
                Node::State(i) => Some(l.load(x, i)),
                Node::Input(i) => Some(l.load(u, i)),
                Node::Param(i) => Some(l.load(p, i)),
                Node::Arg(_) => Some(l.b.ins().f64const(f64::NAN)),
                _ => None,
            };
            if let Some(v) = v {
                l.vals[id.idx()] = Some(v);
            }
        }
        l.block(&roots)?;
        for s in stores {
            match s {
                Store::Dense { ptr, roots } => {
                    for (k, &r) in roots.iter().enumerate() {
                        let v = l.number(r);
                        l.store(outs[*ptr], k, v);
                    }
                }
                Store::Scatter {
                    ptr,
                    roots,
                    slots,
                    len,
                } => {
                    let written: HashSet<usize> = slots.iter().copied().collect();
                    if *len - written.len() > ZERO_CALL_ABOVE {
                        let n = l.b.ins().iconst(types::I64, *len as i64);
                        l.call_void("symdyn_jit_zero", &[outs[*ptr], n])?;
                    } else {
                        let zero = l.b.ins().f64const(0.0);
                        for k in (0..*len).filter(|k| !written.contains(k)) {
                            l.store(outs[*ptr], k, zero);
                        }
                    }
                    for (&r, &k) in roots.iter().zip(slots) {
                        let v = l.number(r);
                        l.store(outs[*ptr], k, v);
                    }
                }
            }
        }
        l.b.ins().return_(&[]);
        let config = l.module.target_config();
        l.b.finalize(config);
        Ok(())
    }

    fn load(&mut self, base: Value, i: u32) -> Value {
        let off = i32::try_from(8 * u64::from(i)).unwrap_or(i32::MAX);
        self.b.ins().load(types::F64, TRUSTED, base, off)
    }

    fn store(&mut self, base: Value, k: usize, v: Value) {
        let off = i32::try_from(8 * k).unwrap_or(i32::MAX);
        self.b.ins().store(TRUSTED, v, base, off);
    }

    /// The value of `id` as a number (a boolean root as 1.0 or 0.0).
    fn number(&mut self, id: Id) -> Value {
        let v = self.get(id);
        if self.g.is_bool(id) {
            let one = self.b.ins().f64const(1.0);
            let zero = self.b.ins().f64const(0.0);
            self.b.ins().select(v, one, zero)
        } else {
            v
        }
    }

    fn get(&self, id: Id) -> Value {
        self.vals[id.idx()].unwrap_or_else(|| unreachable!("node {id:?} is scheduled"))
    }

    /// Computes what `roots` need unconditionally, given what is available: level by
    /// level of kernel calls (a node's level is the most kernel calls on a path to it
    /// within the block), first the other nodes of the level in id order, then its
    /// kernel calls, four of one function at a time through the four-lane kernels.
    fn block(&mut self, roots: &[Id]) -> Result<(), String> {
        let nodes = unconditional(self.g, roots, &self.avail);
        for unit in schedule(self.g, &nodes, &self.avail) {
            match unit {
                Unit::One(id) => {
                    let v = self.node(id)?;
                    self.set(id, v);
                }
                Unit::Lanes(name, ids) => self.lanes(name, &ids)?,
            }
        }
        Ok(())
    }

    fn set(&mut self, id: Id, v: Value) {
        self.vals[id.idx()] = Some(v);
        self.avail.insert(id);
        self.log.push(id);
    }

    /// Two to four calls of one kernel as one call of its four-lane form (the unused
    /// lanes repeat the first call's operands).
    fn lanes(&mut self, name: &'static str, ids: &[Id]) -> Result<(), String> {
        let slot = match self.slot {
            Some(s) => s,
            None => {
                let s = self.b.create_sized_stack_slot(StackSlotData::new(
                    StackSlotKind::ExplicitSlot,
                    12 * 8,
                    3,
                ));
                self.slot = Some(s);
                s
            }
        };
        let operands = |g: &Graph, id: Id| -> Vec<Id> { g.node(id).children().collect() };
        let arity = operands(self.g, ids[0]).len();
        for lane in 0..4 {
            let id = ids.get(lane).copied().unwrap_or(ids[0]);
            for (k, a) in operands(self.g, id).into_iter().enumerate() {
                let v = self.get(a);
                let off = i32::try_from(8 * (4 * k + lane)).unwrap_or(0);
                self.b.ins().stack_store(types::I64, v, slot, off);
            }
        }
        let inp = self.b.ins().stack_addr(types::I64, slot, 0);
        let out = self.b.ins().stack_addr(types::I64, slot, 64);
        let _ = arity;
        self.call_void(name, &[inp, out])?;
        for (lane, &id) in ids.iter().enumerate() {
            let v = self.b.ins().stack_load(
                types::I64,
                types::F64,
                slot,
                i32::try_from(64 + 8 * lane).unwrap_or(0),
            );
            self.set(id, v);
        }
        Ok(())
    }

    /// The value of `root` computed in the current (branch) block; what that needed is
    /// forgotten afterwards, as it does not dominate the code after the branch.
    fn branch(&mut self, root: Id) -> Result<Value, String> {
        let mark = self.log.len();
        self.block(&[root])?;
        let v = self.get(root);
        for id in self.log.split_off(mark) {
            self.avail.remove(&id);
            self.vals[id.idx()] = None;
        }
        Ok(v)
    }

    fn call(&mut self, name: &'static str, args: &[Value]) -> Result<Value, String> {
        let inst = self.call_inst(name, args)?;
        Ok(self.b.inst_results(inst)[0])
    }

    fn call_void(&mut self, name: &'static str, args: &[Value]) -> Result<(), String> {
        self.call_inst(name, args).map(|_| ())
    }

    fn call_inst(&mut self, name: &'static str, args: &[Value]) -> Result<Inst, String> {
        let fr = match self.refs.get(name) {
            Some(&r) => r,
            None => {
                let id = *self
                    .imports
                    .ids
                    .get(name)
                    .ok_or_else(|| format!("no helper `{name}`"))?;
                let r = self.module.declare_func_in_func(id, self.b.func);
                self.refs.insert(name, r);
                r
            }
        };
        Ok(self.b.ins().call(fr, args))
    }

    fn helper(&mut self, h: Helper, args: &[Value]) -> Result<Value, String> {
        self.call(h.name(), args)
    }

    fn node(&mut self, id: Id) -> Result<Value, String> {
        use Helper::{Binary, Unary};
        let n = self.g.node(id);
        Ok(match n {
            Node::Un(op, a) => {
                let a = self.get(a);
                let ins = self.b.ins();
                match op {
                    Op1::Neg => ins.fneg(a),
                    Op1::Abs => ins.fabs(a),
                    Op1::Sqrt => ins.sqrt(a),
                    Op1::Not => ins.bxor_imm_u(a, 1),
                    Op1::Sin => self.helper(Unary("symdyn_jit_sin"), &[a])?,
                    Op1::Cos => self.helper(Unary("symdyn_jit_cos"), &[a])?,
                    Op1::Atan => self.helper(Unary("symdyn_jit_atan"), &[a])?,
                    Op1::Tanh => self.helper(Unary("symdyn_jit_tanh"), &[a])?,
                    Op1::Exp => self.helper(Unary("symdyn_jit_exp"), &[a])?,
                    Op1::Ln => self.helper(Unary("symdyn_jit_ln"), &[a])?,
                    Op1::Tan => self.helper(Unary("symdyn_jit_std_tan"), &[a])?,
                    Op1::Asin => self.helper(Unary("symdyn_jit_std_asin"), &[a])?,
                    Op1::Acos => self.helper(Unary("symdyn_jit_std_acos"), &[a])?,
                    Op1::Sinh => self.helper(Unary("symdyn_jit_std_sinh"), &[a])?,
                    Op1::Cosh => self.helper(Unary("symdyn_jit_std_cosh"), &[a])?,
                    Op1::Log10 => self.helper(Unary("symdyn_jit_std_log10"), &[a])?,
                    Op1::Cbrt => self.helper(Unary("symdyn_jit_std_cbrt"), &[a])?,
                    // `f64::signum`: ±1 with the sign of `a` (so of a zero too), NaN for NaN.
                    Op1::Signum => {
                        let one = ins.f64const(1.0);
                        let s = self.b.ins().fcopysign(one, a);
                        let nan = self.b.ins().fcmp(FloatCC::Unordered, a, a);
                        self.b.ins().select(nan, a, s)
                    }
                }
            }
            Node::Bin(op, a, c) => {
                let (a, c) = (self.get(a), self.get(c));
                let ins = self.b.ins();
                match op {
                    Op2::Add => ins.fadd(a, c),
                    Op2::Sub => ins.fsub(a, c),
                    Op2::Mul => ins.fmul(a, c),
                    Op2::Div => ins.fdiv(a, c),
                    Op2::Lt => ins.fcmp(FloatCC::LessThan, a, c),
                    Op2::Le => ins.fcmp(FloatCC::LessThanOrEqual, a, c),
                    Op2::Gt => ins.fcmp(FloatCC::GreaterThan, a, c),
                    Op2::Ge => ins.fcmp(FloatCC::GreaterThanOrEqual, a, c),
                    Op2::Eq => ins.fcmp(FloatCC::Equal, a, c),
                    Op2::Ne => ins.fcmp(FloatCC::NotEqual, a, c),
                    Op2::And => ins.band(a, c),
                    Op2::Or => ins.bor(a, c),
                    Op2::Pow => self.helper(Binary("symdyn_jit_std_powf"), &[a, c])?,
                    Op2::Atan2 => self.helper(Binary("symdyn_jit_atan2"), &[a, c])?,
                    Op2::Hypot => self.helper(Binary("symdyn_jit_std_hypot"), &[a, c])?,
                    // `f64::min`/`max` as LLVM lowers minnum/maxnum on x86-64: the second
                    // operand where it is smaller (larger), else the first; the second
                    // where the first is NaN (so a NaN operand yields the other one).
                    Op2::Min | Op2::Max => {
                        let cc = if op == Op2::Min {
                            FloatCC::LessThan
                        } else {
                            FloatCC::GreaterThan
                        };
                        let second = ins.fcmp(cc, c, a);
                        let m = self.b.ins().select(second, c, a);
                        let nan = self.b.ins().fcmp(FloatCC::Unordered, a, a);
                        self.b.ins().select(nan, c, m)
                    }
                }
            }
            Node::Powi(a, n) => {
                let a = self.get(a);
                self.powi(a, n)
            }
            Node::Table(k, a) | Node::TableSlope(k, a) => {
                let a = self.get(a);
                let t = self
                    .tables
                    .get(k as usize)
                    .ok_or_else(|| format!("no table {k}"))?;
                let ptrs = [
                    t.x.as_ptr() as i64,
                    t.y.as_ptr() as i64,
                    t.s.as_ptr() as i64,
                ];
                let len = t.x.len() as i64;
                let mut args: Vec<Value> = ptrs
                    .iter()
                    .map(|&v| self.b.ins().iconst(types::I64, v))
                    .collect();
                args.push(self.b.ins().iconst(types::I64, len));
                args.push(a);
                let name = if matches!(n, Node::Table(..)) {
                    "symdyn_jit_table"
                } else {
                    "symdyn_jit_table_slope"
                };
                self.call(name, &args)?
            }
            Node::Select(c, a, e) => {
                let cv = self.get(c);
                let ty = if self.g.is_bool(a) {
                    types::I8
                } else {
                    types::F64
                };
                let (then_b, else_b, merge) = (
                    self.b.create_block(),
                    self.b.create_block(),
                    self.b.create_block(),
                );
                self.b.append_block_param(merge, ty);
                self.b.ins().brif(cv, then_b, &[], else_b, &[]);
                for (blk, arm) in [(then_b, a), (else_b, e)] {
                    self.b.switch_to_block(blk);
                    self.b.seal_block(blk);
                    let v = self.branch(arm)?;
                    self.b.ins().jump(merge, &[v.into()]);
                }
                self.b.switch_to_block(merge);
                self.b.seal_block(merge);
                self.b.block_params(merge)[0]
            }
            leaf => return Err(format!("leaf {leaf:?} was not loaded")),
        })
    }

    /// `a.powi(n)` as compiler-rt's `__powidf2` and LLVM's expansion of a constant
    /// exponent compute it: square and multiply from the lowest bit, then `1 / r` for a
    /// negative exponent.
    fn powi(&mut self, a: Value, n: i32) -> Value {
        let mut bits = i64::from(n).unsigned_abs();
        let mut r: Option<Value> = None;
        let mut sq = a;
        while bits != 0 {
            if bits & 1 == 1 {
                r = Some(match r {
                    Some(r) => self.b.ins().fmul(r, sq),
                    None => sq,
                });
            }
            bits >>= 1;
            if bits != 0 {
                sq = self.b.ins().fmul(sq, sq);
            }
        }
        let r = r.unwrap_or_else(|| self.b.ins().f64const(1.0));
        if n < 0 {
            let one = self.b.ins().f64const(1.0);
            self.b.ins().fdiv(one, r)
        } else {
            r
        }
    }
}

/// One step of a block's schedule.
enum Unit {
    /// One node.
    One(Id),
    /// Two to four calls of one kernel, by the four-lane helper's symbol.
    Lanes(&'static str, Vec<Id>),
}

/// The four-lane helper of a kernel call node.
fn lane_kernel(g: &Graph, id: Id) -> Option<&'static str> {
    Some(match g.node(id) {
        Node::Un(Op1::Atan, _) => "symdyn_jit_atan_x4",
        Node::Un(Op1::Sin, _) => "symdyn_jit_sin_x4",
        Node::Un(Op1::Cos, _) => "symdyn_jit_cos_x4",
        Node::Un(Op1::Exp, _) => "symdyn_jit_exp_x4",
        Node::Un(Op1::Tanh, _) => "symdyn_jit_tanh_x4",
        Node::Un(Op1::Ln, _) => "symdyn_jit_ln_x4",
        Node::Bin(Op2::Atan2, _, _) => "symdyn_jit_atan2_x4",
        _ => return None,
    })
}

/// `nodes` (one block, in id order) by level of kernel calls; see [`Lower::block`].
fn schedule(g: &Graph, nodes: &[Id], avail: &HashSet<Id>) -> Vec<Unit> {
    let set: HashSet<Id> = nodes.iter().copied().collect();
    let mut level: HashMap<Id, u32> = HashMap::with_capacity(nodes.len());
    let after = |level: &HashMap<Id, u32>, d: Id| -> u32 {
        level
            .get(&d)
            .map_or(0, |l| l + u32::from(lane_kernel(g, d).is_some()))
    };
    for &id in nodes {
        let mut l = 0;
        let mut deps: Vec<Id> = Vec::new();
        match g.node(id) {
            // A branch block reads what the block computes: the select waits for all of
            // it (below the select, through the arms, up to the block's own nodes).
            Node::Select(c, a, b) => {
                deps.push(c);
                let mut seen = HashSet::new();
                let mut stack = vec![a, b];
                while let Some(n) = stack.pop() {
                    if !seen.insert(n) || g.node(n).is_leaf() || avail.contains(&n) {
                        continue;
                    }
                    if set.contains(&n) {
                        deps.push(n);
                    } else {
                        stack.extend(g.node(n).children());
                    }
                }
            }
            n => deps.extend(n.children().filter(|c| set.contains(c))),
        }
        for d in deps {
            l = l.max(after(&level, d));
        }
        level.insert(id, l);
    }
    let top = nodes.iter().map(|id| level[id]).max().unwrap_or(0);
    let mut units = Vec::with_capacity(nodes.len());
    for l in 0..=top {
        let here: Vec<Id> = nodes.iter().copied().filter(|id| level[id] == l).collect();
        let mut groups: Vec<(&'static str, Vec<Id>)> = Vec::new();
        for &id in &here {
            match lane_kernel(g, id) {
                None => units.push(Unit::One(id)),
                Some(k) => match groups.iter_mut().find(|(n, v)| *n == k && v.len() < 4) {
                    Some((_, v)) => v.push(id),
                    None => groups.push((k, vec![id])),
                },
            }
        }
        for (k, ids) in groups {
            if ids.len() == 1 {
                units.push(Unit::One(ids[0]));
            } else {
                units.push(Unit::Lanes(k, ids));
            }
        }
    }
    units
}
