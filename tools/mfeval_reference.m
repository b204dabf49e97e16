% The camber/speed/pressure reference values of assets/tyres/reference/*.camber.csv,
% from MFeval 4.3.1 in GNU Octave (MFeval is not part of symdyn; see
% assets/tyres/README.md for where a copy comes from):
%
%   cd assets/tyres
%   octave --no-gui --eval "addpath('SHIM'); addpath('DIR'); \
%     source('../../tools/mfeval_reference.m')"
%
% DIR holds MFeval's package folder `+mfeval` (Solver.m, readTIR.m, coefficientCheck.m)
% and not its top-level mfeval.m: in Octave a function named like a package hides it, so
% `mfeval.readTIR` inside mfeval.m would call mfeval.m itself. This script does what
% mfeval.m does after checking its arguments: readTIR, then Solver.fullSteadyState.
% SHIM holds `+coder/extrinsic.m`, an empty function: `coder.extrinsic` is a MATLAB
% Coder declaration that Octave lacks.
%
% Each row of reference/camber_grid.csv is [Fz kappa alpha gamma phit Vx P] with
% Fz = fz_rel * FNOMIN, phit = 0, Vx and P as given; the mode is the file's (111 for
% MF 6.1, 121 for MF 5.2 and PAC2002, as the other reference files).
grid = dlmread('reference/camber_grid.csv', ',', 1, 0);
files = {
  'mfeval-examples/MagicFormula61_Parameters.tir', 111, 'MagicFormula61_Parameters.mode111.camber.csv';
  'mfeval-examples/PacejkaBook_Defaults.tir', 111, 'PacejkaBook_Defaults.mode111.camber.csv';
  'mfeval-examples/MagicFormula52_Parameters.tir', 121, 'MagicFormula52_Parameters.mode121.camber.csv';
  'chrono/pactest.tir', 121, 'pactest.pac2002.mode121.camber.csv';
};
head = 'Fx,Fy,Fz,Mx,My,Mz,kappa,alpha,gamma,phit,Vx,P,Re,rho,two_a,t,mux,muy,omega,Rl,two_b,Mzr,Cx,Cy,Cz,Kya,sigmax,sigmay,instKya,Kxk';
for i = 1:rows(files)
  p = mfeval.readTIR(files{i, 1});
  n = rows(grid);
  in = [grid(:, 1) * p.FNOMIN, grid(:, 2), grid(:, 3), grid(:, 4), zeros(n, 1), grid(:, 5), grid(:, 6)];
  if ~isfield(p, 'FITTYP') || ~any(p.FITTYP == [6 21 61 62])
    p.FITTYP = 6; % PAC2002 without FITTYP (readTIR gives 0): the MF 5.2 path
  end
  solver = mfeval.Solver;
  out = solver.fullSteadyState(p, in, files{i, 2});
  f = fopen(['reference/' files{i, 3}], 'w');
  fprintf(f, '%s\n', head);
  for r = 1:n
    fprintf(f, '%s\n', strjoin(arrayfun(@(v) sprintf('%.17g', v), out(r, :), 'UniformOutput', false), ','));
  end
  fclose(f);
end
