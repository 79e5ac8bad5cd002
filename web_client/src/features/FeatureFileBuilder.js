// The feature net being built in the page, and its file form (the same JSON the CLI reads,
// proto/schemas/features.schema.json): features as vertex-id pairs, chains, multichains, loops,
// per-feature trajectories and options.
//
//   const net = new FeatureFileBuilder();
//   const f0 = net.addFeature( 12, 40 );
//   const f1 = net.addFeature( 7, 3 );
//   net.addChain( f0, f1 );
//   JSON.stringify( net.toJSON() );

const PREFIX = 'FeatureFileBuilder: ';

function isVertexId( v ) {

	return Number.isInteger( v ) && v >= 0;

}

function isPoint( v ) {

	return Array.isArray( v ) && v.length === 3 && v.every( Number.isFinite );

}

function isVec3( v ) {

	return isPoint( v );

}

export const ROUTING = [ 'consistent', 'sequential' ];

export class FeatureFileBuilder {

	constructor() {

		this.features = []; // { a: id | [x,y,z], b: id | [x,y,z] }
		this.chains = []; // [ i, j ]
		this.multichains = []; // [ i, j, k, ... ]
		this.loops = []; // [ i, j, k, ... ] (last joins first)
		this.trajectories = new Map(); // feature index -> { tangent_a, tangent_b, start, end }
		this.options = {};

	}

	get featureCount() {

		return this.features.length;

	}

	setOption( name, value ) {

		if ( value === undefined || value === null ) delete this.options[ name ];
		else this.options[ name ] = value;
		return this;

	}

	setCompleteNet( on ) {

		return this.setOption( 'complete_net', on ? true : undefined );

	}

	/** Adds a feature pair and returns its index. */
	addFeature( a, b ) {

		this._checkSide( a, 'a' );
		this._checkSide( b, 'b' );
		const dupA = this.findFeature( 'a', a );
		if ( dupA >= 0 ) throw new Error( PREFIX + 'vertex ' + JSON.stringify( a ) + ' on A is already feature ' + dupA );
		const dupB = this.findFeature( 'b', b );
		if ( dupB >= 0 ) throw new Error( PREFIX + 'vertex ' + JSON.stringify( b ) + ' on B is already feature ' + dupB );
		this.features.push( { a, b } );
		return this.features.length - 1;

	}

	/** Index of the feature whose side ('a' or 'b') is vertex v, or -1. */
	findFeature( side, v ) {

		for ( let i = 0; i < this.features.length; i ++ ) {

			const s = this.features[ i ][ side ];
			if ( s === v ) return i;
			if ( Array.isArray( s ) && Array.isArray( v ) && s.every( ( x, k ) => x === v[ k ] ) ) return i;

		}

		return - 1;

	}

	/** Moves one side of a feature to another vertex. */
	moveFeature( index, side, v ) {

		this._checkIndex( index, 'feature' );
		if ( side !== 'a' && side !== 'b' ) throw new Error( PREFIX + 'side must be "a" or "b", got ' + side );
		this._checkSide( v, side );
		const other = this.findFeature( side, v );
		if ( other >= 0 && other !== index ) throw new Error( PREFIX + 'vertex ' + JSON.stringify( v ) + ' on ' + side.toUpperCase() + ' is already feature ' + other );
		this.features[ index ][ side ] = v;
		return this;

	}

	/** Deletes a feature with every chain that uses it; later indices shift down by one. */
	deleteFeature( index ) {

		this._checkIndex( index, 'feature' );
		this.features.splice( index, 1 );
		const remap = ( i ) => ( i > index ? i - 1 : i );
		this.chains = this.chains.filter( ( c ) => ! c.includes( index ) ).map( ( c ) => c.map( remap ) );
		// A multi-chain or loop through the feature is cut there: the pieces stay as multi-chains.
		const cut = ( seq, closed ) => {

			const k = seq.indexOf( index );
			if ( k < 0 ) return [ { seq: seq.map( remap ), closed } ];
			if ( closed ) {

				const open = seq.slice( k + 1 ).concat( seq.slice( 0, k ) );
				return [ { seq: open.map( remap ), closed: false } ];

			}

			return [ { seq: seq.slice( 0, k ).map( remap ), closed: false }, { seq: seq.slice( k + 1 ).map( remap ), closed: false } ];

		};

		const pieces = [];
		for ( const m of this.multichains ) pieces.push( ...cut( m, false ) );
		for ( const l of this.loops ) pieces.push( ...cut( l, true ) );
		this.multichains = [];
		this.loops = [];
		for ( const p of pieces ) this._addSequence( p.seq, p.closed );
		const traj = new Map();
		for ( const [ f, t ] of this.trajectories ) {

			if ( f === index ) continue;
			traj.set( remap( f ), { ...t, feature: remap( f ) } );

		}

		this.trajectories = traj;
		return this;

	}

	addChain( i, j ) {

		this._checkIndex( i, 'feature' );
		this._checkIndex( j, 'feature' );
		if ( i === j ) throw new Error( PREFIX + 'a chain needs two different features, got ' + i + ' twice' );
		if ( this.hasChain( i, j ) ) throw new Error( PREFIX + 'features ' + i + ' and ' + j + ' are already joined' );
		this.chains.push( [ i, j ] );
		return this;

	}

	addMultichain( seq ) {

		return this._addSequenceChecked( seq, false );

	}

	addLoop( seq ) {

		if ( seq.length < 3 ) throw new Error( PREFIX + 'a loop needs at least 3 features, got ' + seq.length );
		return this._addSequenceChecked( seq, true );

	}

	/** Every chain of the net as [i, j] pairs, in file order (chains, multichains, loops). */
	edges() {

		const out = [];
		for ( const c of this.chains ) out.push( { from: c[ 0 ], to: c[ 1 ], source: 'chains' } );
		for ( const m of this.multichains ) for ( let k = 0; k + 1 < m.length; k ++ ) out.push( { from: m[ k ], to: m[ k + 1 ], source: 'multichains' } );
		for ( const l of this.loops ) for ( let k = 0; k < l.length; k ++ ) out.push( { from: l[ k ], to: l[ ( k + 1 ) % l.length ], source: 'loops' } );
		return out;

	}

	hasChain( i, j ) {

		return this.edges().some( ( e ) => ( e.from === i && e.to === j ) || ( e.from === j && e.to === i ) );

	}

	/** Removes the chain between features i and j wherever it is stored. */
	removeChain( i, j ) {

		const same = ( a, b ) => ( a === i && b === j ) || ( a === j && b === i );
		const before = this.chains.length;
		this.chains = this.chains.filter( ( c ) => ! same( c[ 0 ], c[ 1 ] ) );
		if ( this.chains.length !== before ) return this;
		for ( let m = 0; m < this.multichains.length; m ++ ) {

			const seq = this.multichains[ m ];
			for ( let k = 0; k + 1 < seq.length; k ++ ) {

				if ( ! same( seq[ k ], seq[ k + 1 ] ) ) continue;
				this.multichains.splice( m, 1 );
				this._addSequence( seq.slice( 0, k + 1 ), false );
				this._addSequence( seq.slice( k + 1 ), false );
				return this;

			}

		}

		for ( let m = 0; m < this.loops.length; m ++ ) {

			const seq = this.loops[ m ];
			for ( let k = 0; k < seq.length; k ++ ) {

				if ( ! same( seq[ k ], seq[ ( k + 1 ) % seq.length ] ) ) continue;
				this.loops.splice( m, 1 );
				const open = seq.slice( k + 1 ).concat( seq.slice( 0, k + 1 ) );
				this._addSequence( open, false );
				return this;

			}

		}

		throw new Error( PREFIX + 'no chain joins features ' + i + ' and ' + j );

	}

	/**
	 * Splits the chain i–j at a new feature (a, b): the chain becomes i–new and new–j.
	 * Returns the new feature's index.
	 */
	splitChain( i, j, a, b ) {

		if ( ! this.hasChain( i, j ) ) throw new Error( PREFIX + 'no chain joins features ' + i + ' and ' + j );
		const n = this.addFeature( a, b );
		const same = ( x, y ) => ( x === i && y === j ) || ( x === j && y === i );
		for ( let c = 0; c < this.chains.length; c ++ ) {

			const [ x, y ] = this.chains[ c ];
			if ( same( x, y ) ) {

				this.chains.splice( c, 1, [ x, n ], [ n, y ] );
				return n;

			}

		}

		const insert = ( list, closed ) => {

			for ( const seq of list ) {

				const len = closed ? seq.length : seq.length - 1;
				for ( let k = 0; k < len; k ++ ) {

					if ( same( seq[ k ], seq[ ( k + 1 ) % seq.length ] ) ) {

						seq.splice( k + 1, 0, n );
						return true;

					}

				}

			}

			return false;

		};

		if ( ! insert( this.multichains, false ) ) insert( this.loops, true );
		return n;

	}

	setTrajectory( feature, { tangent_a, tangent_b, start, end } = {} ) {

		this._checkIndex( feature, 'feature' );
		const t = { feature };
		if ( tangent_a !== undefined ) {

			if ( ! isVec3( tangent_a ) ) throw new Error( PREFIX + 'trajectories[feature ' + feature + '].tangent_a must be [x, y, z]' );
			t.tangent_a = tangent_a.slice();

		}

		if ( tangent_b !== undefined ) {

			if ( ! isVec3( tangent_b ) ) throw new Error( PREFIX + 'trajectories[feature ' + feature + '].tangent_b must be [x, y, z]' );
			t.tangent_b = tangent_b.slice();

		}

		if ( start !== undefined ) t.start = start;
		if ( end !== undefined ) t.end = end;
		if ( t.start !== undefined && t.end !== undefined && ! ( t.start >= 0 && t.end <= 1 && t.start < t.end ) ) {

			throw new Error( PREFIX + 'trajectories[feature ' + feature + ']: need 0 <= start < end <= 1, got ' + t.start + ', ' + t.end );

		}

		this.trajectories.set( feature, { ...( this.trajectories.get( feature ) || {} ), ...t } );
		return this;

	}

	clear() {

		this.features = [];
		this.chains = [];
		this.multichains = [];
		this.loops = [];
		this.trajectories = new Map();
		return this;

	}

	/** The feature file as a plain object (JSON.stringify it to save). */
	toJSON() {

		const out = { features: this.features.map( ( f ) => ( { a: f.a, b: f.b } ) ) };
		if ( this.chains.length ) out.chains = this.chains.map( ( c ) => c.slice() );
		if ( this.multichains.length ) out.multichains = this.multichains.map( ( c ) => c.slice() );
		if ( this.loops.length ) out.loops = this.loops.map( ( c ) => c.slice() );
		if ( this.trajectories.size ) {

			out.trajectories = [ ...this.trajectories.values() ].sort( ( x, y ) => x.feature - y.feature ).map( ( t ) => ( { ...t } ) );

		}

		out.options = { ...this.options };
		return out;

	}

	/** Replaces this net by the one in a parsed feature file; errors name the field path. */
	fromJSON( json ) {

		if ( json === null || typeof json !== 'object' || Array.isArray( json ) ) throw new Error( PREFIX + 'the feature file must be a JSON object' );
		const known = [ 'features', 'chains', 'multichains', 'loops', 'trajectories', 'options' ];
		for ( const k of Object.keys( json ) ) if ( ! known.includes( k ) ) throw new Error( PREFIX + 'unknown field "' + k + '"' );
		if ( ! Array.isArray( json.features ) ) throw new Error( PREFIX + 'features must be an array' );
		const next = new FeatureFileBuilder();
		json.features.forEach( ( f, i ) => {

			if ( f === null || typeof f !== 'object' ) throw new Error( PREFIX + 'features[' + i + '] must be an object {a, b}' );
			for ( const k of Object.keys( f ) ) if ( k !== 'a' && k !== 'b' ) throw new Error( PREFIX + 'features[' + i + ']: unknown field "' + k + '"' );
			if ( ! isVertexId( f.a ) && ! isPoint( f.a ) ) throw new Error( PREFIX + 'features[' + i + '].a must be a vertex id or [x, y, z]' );
			if ( ! isVertexId( f.b ) && ! isPoint( f.b ) ) throw new Error( PREFIX + 'features[' + i + '].b must be a vertex id or [x, y, z]' );
			try {

				next.addFeature( f.a, f.b );

			} catch ( e ) {

				throw new Error( PREFIX + 'features[' + i + ']: ' + e.message.slice( PREFIX.length ) );

			}

		} );

		const checkList = ( name, list, minLen ) => {

			if ( list === undefined ) return [];
			if ( ! Array.isArray( list ) ) throw new Error( PREFIX + name + ' must be an array' );
			return list.map( ( seq, i ) => {

				if ( ! Array.isArray( seq ) || seq.length < minLen || ( name === 'chains' && seq.length !== 2 ) ) {

					throw new Error( PREFIX + name + '[' + i + '] must be an array of ' + ( name === 'chains' ? '2' : 'at least ' + minLen ) + ' feature indices' );

				}

				seq.forEach( ( f, k ) => {

					if ( ! Number.isInteger( f ) || f < 0 || f >= next.features.length ) {

						throw new Error( PREFIX + name + '[' + i + '][' + k + '] = ' + JSON.stringify( f ) + ' is not a feature index (0..' + ( next.features.length - 1 ) + ')' );

					}

					if ( k > 0 && seq[ k - 1 ] === f ) throw new Error( PREFIX + name + '[' + i + '][' + k + ']: a chain from feature ' + f + ' to itself' );

				} );
				if ( name === 'loops' && seq[ 0 ] === seq[ seq.length - 1 ] ) throw new Error( PREFIX + name + '[' + i + ']: a chain from feature ' + seq[ 0 ] + ' to itself' );
				return seq.slice();

			} );

		};

		next.chains = checkList( 'chains', json.chains, 2 );
		next.multichains = checkList( 'multichains', json.multichains, 2 );
		next.loops = checkList( 'loops', json.loops, 3 );
		if ( json.trajectories !== undefined ) {

			if ( ! Array.isArray( json.trajectories ) ) throw new Error( PREFIX + 'trajectories must be an array' );
			json.trajectories.forEach( ( t, i ) => {

				if ( t === null || typeof t !== 'object' ) throw new Error( PREFIX + 'trajectories[' + i + '] must be an object' );
				for ( const k of Object.keys( t ) ) {

					if ( ! [ 'feature', 'tangent_a', 'tangent_b', 'start', 'end' ].includes( k ) ) throw new Error( PREFIX + 'trajectories[' + i + ']: unknown field "' + k + '"' );

				}

				if ( ! Number.isInteger( t.feature ) || t.feature < 0 || t.feature >= next.features.length ) {

					throw new Error( PREFIX + 'trajectories[' + i + '].feature = ' + JSON.stringify( t.feature ) + ' is not a feature index' );

				}

				try {

					next.setTrajectory( t.feature, t );

				} catch ( e ) {

					throw new Error( PREFIX + 'trajectories[' + i + ']: ' + e.message.slice( PREFIX.length ) );

				}

			} );

		}

		if ( json.options !== undefined ) {

			if ( json.options === null || typeof json.options !== 'object' || Array.isArray( json.options ) ) throw new Error( PREFIX + 'options must be an object' );
			if ( json.options.routing !== undefined && ! ROUTING.includes( json.options.routing ) ) {

				throw new Error( PREFIX + 'options.routing must be one of ' + ROUTING.join( ', ' ) + ', got ' + JSON.stringify( json.options.routing ) );

			}

			next.options = { ...json.options };

		}

		Object.assign( this, next );
		return this;

	}

	parse( text ) {

		let json;
		try {

			json = JSON.parse( text );

		} catch ( e ) {

			throw new Error( PREFIX + 'not JSON: ' + e.message );

		}

		return this.fromJSON( json );

	}

	_addSequenceChecked( seq, closed ) {

		if ( ! Array.isArray( seq ) || seq.length < 2 ) throw new Error( PREFIX + 'a multi-chain needs at least 2 features' );
		const n = closed ? seq.length : seq.length - 1;
		for ( let k = 0; k < seq.length; k ++ ) this._checkIndex( seq[ k ], 'feature' );
		for ( let k = 0; k < n; k ++ ) {

			const i = seq[ k ], j = seq[ ( k + 1 ) % seq.length ];
			if ( i === j ) throw new Error( PREFIX + 'a chain needs two different features, got ' + i + ' twice' );
			if ( this.hasChain( i, j ) ) throw new Error( PREFIX + 'features ' + i + ' and ' + j + ' are already joined' );

		}

		this._addSequence( seq.slice(), closed );
		return this;

	}

	_addSequence( seq, closed ) {

		if ( closed && seq.length >= 3 ) this.loops.push( seq );
		else if ( seq.length === 2 ) this.chains.push( seq );
		else if ( seq.length > 2 ) this.multichains.push( seq );

	}

	_checkSide( v, side ) {

		if ( ! isVertexId( v ) && ! isPoint( v ) ) throw new Error( PREFIX + 'feature side ' + side + ' must be a vertex id or [x, y, z], got ' + JSON.stringify( v ) );

	}

	_checkIndex( i, what ) {

		if ( ! Number.isInteger( i ) || i < 0 || i >= this.features.length ) throw new Error( PREFIX + 'no ' + what + ' ' + i + ' (have ' + this.features.length + ')' );

	}

}
