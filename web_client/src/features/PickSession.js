// What a click means while building the feature net (the paper's section 7): a click on A and a
// click on B make a feature pair (a click on an existing feature chooses it); in "single" mode two
// chosen features make a chain, in "multi" each new feature chains to the last, in "loop" the
// finished sequence also closes, in "pairs" there are no chains (the server completes the net).
// Tools edit instead: remove a chain, split a chain at a clicked vertex, move or delete a feature.

const PREFIX = 'PickSession: ';
export const MODES = [ 'single', 'multi', 'loop', 'pairs' ];
export const TOOLS = [ 'pick', 'remove-chain', 'split-chain', 'move-feature', 'delete-feature' ];

export class PickSession {

	constructor( net ) {

		this.net = net;
		this.mode = 'single';
		this.tool = 'pick';
		this.reset();

	}

	reset() {

		this.pending = null; // { side, vertex } half of a new pair
		this.selected = null; // feature index (single mode's first end; move tool's feature)
		this.sequence = []; // multi / loop features so far
		return this;

	}

	setMode( mode ) {

		if ( ! MODES.includes( mode ) ) throw new Error( PREFIX + 'unknown mode "' + mode + '"' );
		if ( this.canFinish() ) this.finish();
		this.mode = mode;
		this.reset();
		return this;

	}

	setTool( tool ) {

		if ( ! TOOLS.includes( tool ) ) throw new Error( PREFIX + 'unknown tool "' + tool + '"' );
		this.tool = tool;
		this.pending = null;
		this.selected = null;
		return this;

	}

	cancelPending() {

		this.pending = null;
		this.selected = null;
		if ( this.mode === 'loop' && this.sequence.length < 3 ) this.sequence = [];
		return this;

	}

	/**
	 * A click that snapped to vertex `vertex` on side 'a' or 'b'. chainHit (for the chain tools) is
	 * { from, to, index, path, otherPath } with the preview paths as { vertices, points }.
	 * Returns { message } to show, or null.
	 */
	pick( side, vertex, chainHit = null ) {

		if ( side !== 'a' && side !== 'b' ) throw new Error( PREFIX + 'side must be "a" or "b"' );
		switch ( this.tool ) {

			case 'pick': return this._pickFeature( side, vertex );
			case 'remove-chain': {

				if ( ! chainHit ) return { message: 'Click on a chain to remove it.' };
				this.net.removeChain( chainHit.from, chainHit.to );
				return { message: 'Removed the chain ' + chainHit.from + '–' + chainHit.to + '.' };

			}

			case 'split-chain': return this._split( side, chainHit );
			case 'move-feature': {

				const existing = this.net.findFeature( side, vertex );
				if ( this.selected === null ) {

					if ( existing < 0 ) return { message: 'Click a feature to move.' };
					this.selected = existing;
					return { message: 'Now click where feature ' + existing + ' goes on ' + side.toUpperCase() + '.' };

				}

				const f = this.selected;
				this.selected = null;
				if ( existing === f ) return null;
				this.net.moveFeature( f, side, vertex );
				return { message: 'Moved feature ' + f + ' on ' + side.toUpperCase() + ' to vertex ' + vertex + '.' };

			}

			case 'delete-feature': {

				const existing = this.net.findFeature( side, vertex );
				if ( existing < 0 ) return { message: 'Click a feature to delete it.' };
				this.net.deleteFeature( existing );
				this.reset();
				return { message: 'Deleted feature ' + existing + ' and its chains.' };

			}

			default:
				throw new Error( PREFIX + 'unknown tool "' + this.tool + '"' );

		}

	}

	/** Commits the multi-chain or loop being picked. */
	finish() {

		const seq = this.sequence;
		// A loop of two would silently be a chain: say what a loop needs and keep the sequence.
		if ( this.mode === 'loop' && seq.length > 0 && seq.length < 3 ) throw new Error( PREFIX + 'a loop needs at least 3 features (has ' + seq.length + '): add another, or Esc to drop it' );
		this.sequence = [];
		if ( this.mode === 'loop' && seq.length >= 3 ) this.net.addLoop( seq );
		else if ( seq.length >= 2 ) this.net.addMultichain( seq );
		else if ( seq.length ) throw new Error( PREFIX + 'a chain needs at least two features' );
		return this;

	}

	canFinish() {

		return ( this.mode === 'multi' && this.sequence.length >= 2 ) || ( this.mode === 'loop' && this.sequence.length >= 3 );

	}

	/** Chains of the net plus the ones of the sequence being picked. */
	allEdges() {

		const out = this.net.edges();
		for ( let k = 0; k + 1 < this.sequence.length; k ++ ) out.push( { from: this.sequence[ k ], to: this.sequence[ k + 1 ], source: 'pending' } );
		return out;

	}

	hint() {

		if ( this.pending ) return 'Vertex ' + this.pending.vertex + ' on ' + this.pending.side.toUpperCase() + ': now click the matching vertex on ' + ( this.pending.side === 'a' ? 'B' : 'A' ) + ' (Esc cancels).';
		switch ( this.tool ) {

			case 'remove-chain': return 'Click a chain to remove it.';
			case 'split-chain': return 'Click a vertex on a chain to split it there.';
			case 'move-feature': return this.selected === null ? 'Click the feature to move.' : 'Click the new vertex for feature ' + this.selected + '.';
			case 'delete-feature': return 'Click a feature to delete it with its chains.';
			default: break;

		}

		switch ( this.mode ) {

			case 'single': return this.selected === null ? 'Click a vertex on A and its match on B (or an existing feature) to start a chain.' : 'Feature ' + this.selected + ' chosen: choose the other end.';
			case 'multi': return this.sequence.length ? 'Multi-chain ' + this.sequence.join( '–' ) + ': add features, Finish (Enter) ends it.' : 'Choose features in order; each joins the last.';
			case 'loop': return this.sequence.length ? 'Loop ' + this.sequence.join( '–' ) + ': add features, Finish (Enter) closes it.' : 'Choose features around the loop; Finish closes it.';
			case 'pairs': return 'Pick feature pairs only; the server completes the net.';
			default: return '';

		}

	}

	_pickFeature( side, vertex ) {

		const existing = this.net.findFeature( side, vertex );
		if ( existing >= 0 ) {

			this.pending = null;
			return this._choose( existing );

		}

		if ( this.pending && this.pending.side !== side ) {

			const a = side === 'a' ? vertex : this.pending.vertex;
			const b = side === 'b' ? vertex : this.pending.vertex;
			this.pending = null;
			const f = this.net.addFeature( a, b );
			const r = this._choose( f );
			return { message: 'Feature ' + f + ': A ' + a + ' ↔ B ' + b + '.' + ( r && r.message ? ' ' + r.message : '' ) };

		}

		const replaced = this.pending && this.pending.side === side && this.pending.vertex !== vertex ? this.pending.vertex : null;
		this.pending = { side, vertex };
		if ( replaced !== null ) return { message: 'Replaced the waiting pick on ' + side.toUpperCase() + ' (vertex ' + replaced + ') by vertex ' + vertex + '.' };
		return null;

	}

	_choose( f ) {

		switch ( this.mode ) {

			case 'pairs':
				this.selected = f;
				return null;
			case 'single':
				if ( this.selected === null || this.selected === f ) {

					this.selected = f;
					return null;

				}

				{

					const from = this.selected;
					this.selected = null;
					this.net.addChain( from, f );
					return { message: 'Chain ' + from + '–' + f + '.' };

				}

			case 'multi':
			case 'loop': {

				const seq = this.sequence;
				if ( seq[ seq.length - 1 ] === f ) return null;
				if ( this.mode === 'loop' && seq.length >= 3 && f === seq[ 0 ] ) {

					this.finish();
					return { message: 'Loop closed.' };

				}

				if ( seq.includes( f ) ) throw new Error( PREFIX + 'feature ' + f + ' is already in this ' + ( this.mode === 'loop' ? 'loop' : 'multi-chain' ) );
				if ( seq.length && this.net.hasChain( seq[ seq.length - 1 ], f ) ) throw new Error( PREFIX + 'features ' + seq[ seq.length - 1 ] + ' and ' + f + ' are already joined' );
				seq.push( f );
				return null;

			}

			default:
				return null;

		}

	}

	_split( side, hit ) {

		if ( ! hit ) return { message: 'Click on a chain to split it.' };
		const verts = hit.path.vertices;
		if ( hit.index <= 0 || hit.index >= verts.length - 1 ) return { message: 'Click an inner vertex of the chain, not its end.' };
		if ( ! hit.otherPath ) throw new Error( PREFIX + 'the chain ' + hit.from + '–' + hit.to + ' has no preview on the other mesh yet' );
		const here = verts[ hit.index ];
		const other = vertexAtSameArcLength( hit.path, hit.index, hit.otherPath );
		const a = side === 'a' ? here : other;
		const b = side === 'b' ? here : other;
		// Paths run from the chain's `from` feature to its `to` on both meshes.
		const f = this.net.splitChain( hit.from, hit.to, a, b );
		return { message: 'Split chain ' + hit.from + '–' + hit.to + ' at new feature ' + f + ' (A ' + a + ', B ' + b + ').' };

	}

}

/** Cumulative arc lengths of a path's points, normalised to [0, 1]. */
export function arcLengths( points ) {

	const s = [ 0 ];
	for ( let k = 1; k < points.length; k ++ ) {

		const p = points[ k ], q = points[ k - 1 ];
		s.push( s[ k - 1 ] + Math.hypot( p[ 0 ] - q[ 0 ], p[ 1 ] - q[ 1 ], p[ 2 ] - q[ 2 ] ) );

	}

	const total = s[ s.length - 1 ] || 1;
	return s.map( ( x ) => x / total );

}

/**
 * The inner vertex of `other` whose relative arc length is nearest to that of vertex `index` of
 * `path` (the paper's split: the new feature on the other mesh at the same relative position).
 */
export function vertexAtSameArcLength( path, index, other ) {

	const u = arcLengths( path.points )[ index ];
	const s = arcLengths( other.points );
	let best = - 1, bestD = Infinity;
	for ( let k = 1; k + 1 < s.length; k ++ ) {

		const d = Math.abs( s[ k ] - u );
		if ( d < bestD ) {

			bestD = d;
			best = k;

		}

	}

	if ( best < 0 ) throw new Error( PREFIX + 'the chain on the other mesh has no inner vertex to split at (it is a single edge)' );
	return other.vertices[ best ];

}
