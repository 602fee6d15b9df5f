"""The batch engine: many trials at once, compiled (numba, the package's 'batch' extra). The only
package that imports numba; the single-trial engine and the nodes never import it."""
